"""STAND-IN for the Photoneo PhoXi ROS 2 driver (photoneo/PhoXi-ROS-API): not the driver.

Publishes organised clouds the way the real driver does (/work/wt/driver_facts.md, 1.3
and 1.4), from its own process, so that whole-graph tests and benchmarks exercise what a
cell sends:

- ``frame_id`` ``phoxi_camera_sensor`` (the driver's default), stamp = publish time;
- organised ``height x width`` (1032 x 772 or 2064 x 1544 for a PhoXi), ``is_dense``
  false, float32 x, y, z in metres (``--units mm`` sends millimetres, a fault);
- invalid pixels as (0, 0, 0), never NaN (the driver copies every pixel);
- ``--fields xyz``: the ``points`` topic layout (x, y, z, point_step 12);
  ``--fields combined``: the ``point_cloud`` layout of ``publish_combined`` (x, y, z,
  normal_x, normal_y, normal_z, intensity, confidence; point_step 32);
- QoS ``SystemDefaultsQoS`` (the driver's ``rclcpp::SystemDefaultsQoS()``: reliable,
  keep last, volatile on Fast DDS), and no Fast DDS profile of ours: run it with a
  plain environment.

The scene (``--objects`` boxes and cylinders, seeded) is rendered once with the
project's synthetic renderer; each frame is the same points with a new stamp.
``--trigger`` is the driver's default ``trigger_mode: Software``: no frame until
``~/trigger_frame`` (``phoxi_camera_msgs/srv/TriggerFrame``, the test-only copy of
tests/interfaces; ``/phoxi_camera/trigger_frame``) is called; each call answers
``success`` and publishes one frame stamped ``--acquisition-time`` seconds after the call
(frames are stamped after acquisition), printing ``triggered <k> <call ns>``. With
``--topic points`` the cloud is on ``/points``, where the driver's relative name puts it.
``--stop-after N`` stops publishing after N frames but keeps the process (and its
publisher) alive: a frozen camera (``--wait-for-subscriber``: publish and count only
once a subscriber matched). Every publish prints one line
``published <k> <stamp_ns> <milliseconds in publish()>`` on stdout.

    python tests/standins/phoxi_standin.py --width 1032 --height 772 --rate 1
"""

import argparse
import sys
import time

import numpy as np


def render_frame(width, height, objects, seed, units='m', fields='xyz', empty=False):
    """One organised PhoXi-like frame as a push_perception.cloud.RawCloud.

    Frames over a megapixel (2064 x 1544) are rendered at half resolution and each
    pixel repeated 2 x 2 (the ray cast of 3.2 M rays takes ~20 s here; the frame
    keeps its size, layout and bytes per point, its points are in duplicate).
    """
    from push_perception import record_synthetic as rs
    from push_perception.cloud import pack_fields
    scale = 2 if width * height > 1_000_000 and width % 2 == 0 and height % 2 == 0 else 1
    cam = rs.Camera(width=width // scale, height=height // scale,
                    f=427.0 * width / scale / 256)
    rng = np.random.default_rng(seed)
    shapes = [] if empty else rs.random_scene(rng, objects, 0)
    depth, hit = rs.render(shapes, cam)
    xyz, valid = rs.noisy_frame(depth, cam, rng)
    if scale > 1:
        xyz, valid, hit = (np.repeat(np.repeat(a, scale, axis=0), scale, axis=1)
                           for a in (xyz, valid, hit))
    xyz[~valid] = 0.0  # the driver's invalid pixel: (0, 0, 0), not NaN
    if units == 'mm':
        xyz = xyz * np.float32(1000.0)
    cols = {'x': xyz[..., 0], 'y': xyz[..., 1], 'z': xyz[..., 2]}
    if fields == 'combined':
        normals = rs._normals(np.where(valid[..., None], xyz, np.nan).astype(np.float32))
        normals[~np.isfinite(normals)] = 0.0
        cols.update({'normal_x': normals[..., 0], 'normal_y': normals[..., 1],
                     'normal_z': normals[..., 2],
                     'intensity': np.where(hit < 0, 0.35, 0.6).astype(np.float32),
                     'confidence': np.where(valid, 0.9, 0.0).astype(np.float32)})
    return pack_fields(cols)


def _parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--topic', default='/camera/points')
    parser.add_argument('--frame-id', default='phoxi_camera_sensor')
    parser.add_argument('--width', type=int, default=1032)
    parser.add_argument('--height', type=int, default=772)
    parser.add_argument('--fields', choices=['xyz', 'combined'], default='xyz')
    parser.add_argument('--units', choices=['m', 'mm'], default='m')
    parser.add_argument('--objects', type=int, default=3)
    parser.add_argument('--empty', action='store_true', help='an empty bin')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--rate', type=float, default=1.0, help='frames per second')
    parser.add_argument('--frames', type=int, default=0, help='exit after N; 0 = never')
    parser.add_argument('--stop-after', type=int, default=0,
                        help='stop publishing after N frames, stay alive (frozen camera)')
    parser.add_argument('--wait-for-subscriber', action='store_true',
                        help='publish (and count frames) only once a subscriber matched')
    parser.add_argument('--trigger', action='store_true',
                        help='Software trigger mode: one frame per ~/trigger_frame call')
    parser.add_argument('--acquisition-time', type=float, default=0.2,
                        help='seconds from a trigger to the frame (its stamp)')
    return parser.parse_args(argv)


def _cloud_msg(raw, frame_id):
    """The PointCloud2 of a rendered frame (stamped at each publication)."""
    from sensor_msgs.msg import PointCloud2, PointField
    msg = PointCloud2()
    msg.header.frame_id = frame_id
    msg.height, msg.width = raw.height, raw.width
    msg.fields = [PointField(name=f.name, offset=f.offset, datatype=f.datatype, count=1)
                  for f in raw.fields]
    msg.is_bigendian = False
    msg.point_step, msg.row_step = raw.point_step, raw.row_step
    msg.data = raw.data
    msg.is_dense = False
    return msg


def main(argv=None):
    args = _parse_args(argv)

    import rclpy
    from rclpy.qos import qos_profile_system_default
    from sensor_msgs.msg import PointCloud2

    raw = render_frame(args.width, args.height, args.objects, args.seed, args.units,
                       args.fields, args.empty)
    rclpy.init()
    node = rclpy.create_node('phoxi_camera')
    pub = node.create_publisher(PointCloud2, args.topic, qos_profile_system_default)
    msg = _cloud_msg(raw, args.frame_id)
    print(f'standin: {args.width}x{args.height} point_step {raw.point_step} '
          f'({len(raw.data) / 1e6:.1f} MB) on {args.topic} in {args.frame_id!r}', flush=True)
    if args.trigger:
        return _serve_triggers(node, pub, msg, args.acquisition_time)
    period = 1.0 / args.rate
    k = 0
    next_t = time.monotonic()
    try:
        while rclpy.ok() and (args.frames == 0 or k < args.frames):
            rclpy.spin_once(node, timeout_sec=max(0.0, next_t - time.monotonic()))
            if time.monotonic() < next_t:
                continue
            next_t += period
            if args.wait_for_subscriber and k == 0 and pub.get_subscription_count() == 0:
                continue
            if args.stop_after and k >= args.stop_after:
                continue  # frozen: alive, publisher up, nothing sent
            now = node.get_clock().now()
            msg.header.stamp = now.to_msg()
            t0 = time.perf_counter()
            pub.publish(msg)
            k += 1
            print(f'published {k} {now.nanoseconds} {1e3 * (time.perf_counter() - t0):.1f}',
                  flush=True)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _serve_triggers(node, pub, msg, acquisition_time):
    """Software trigger mode: each ~/trigger_frame call publishes one frame."""
    import rclpy
    from phoxi_camera_msgs.srv import TriggerFrame
    from rclpy.duration import Duration
    pending, calls = [], [0]

    def on_trigger(request, response):
        now = node.get_clock().now()
        pending.append(now + Duration(seconds=acquisition_time))
        calls[0] += 1
        print(f'triggered {calls[0]} {now.nanoseconds}', flush=True)
        response.success, response.message = True, ''
        return response
    node.create_service(TriggerFrame, '~/trigger_frame', on_trigger)
    k = 0
    try:
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.02)
            while pending and node.get_clock().now() >= pending[0]:
                msg.header.stamp = pending.pop(0).to_msg()
                pub.publish(msg)
                k += 1
                print(f'published {k} {msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec}'
                      ' 0.0', flush=True)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
