"""STAND-IN for a depth camera returning bad frames (interference, reflections, a frame
cut short): publishes organised garbage clouds on ``/camera/points`` from its own process.

Frames cycle through the kinds of issue 28's burst: all NaN, uniform noise (metres,
around the sensor), noise with 10 % inf pixels. float32 x, y, z, ``frame_id``
``phoxi_camera_sensor``, stamp = publish time, reliable keep-last publisher (the PhoXi
driver's SystemDefaultsQoS). Seeded; each kind is rendered once. Prints one line
``published <k> <kind>`` per frame.

    python tests/standins/garbage_camera.py --width 320 --height 240 --rate 30
"""

import argparse
import sys
import time

import numpy as np

KINDS = ('nan', 'noise', 'noise_inf')


def garbage_points(kind: str, width: int, height: int, rng) -> np.ndarray:
    """(height, width, 3) float32 garbage of ``kind``, sensor frame, metres."""
    if kind == 'nan':
        return np.full((height, width, 3), np.nan, dtype=np.float32)
    xyz = rng.uniform(-1.0, 1.0, (height, width, 3)) + [0.0, 0.0, 1.0]
    if kind == 'noise_inf':
        xyz[rng.random((height, width)) < 0.1] = np.inf
    return xyz.astype(np.float32)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--width', type=int, default=320)
    parser.add_argument('--height', type=int, default=240)
    parser.add_argument('--rate', type=float, default=30.0)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--frame-id', default='phoxi_camera_sensor')
    args = parser.parse_args(argv)
    import rclpy
    from rclpy.qos import qos_profile_system_default
    from sensor_msgs.msg import PointCloud2, PointField
    rng = np.random.default_rng(args.seed)
    data = {k: garbage_points(k, args.width, args.height, rng).tobytes() for k in KINDS}
    fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
              for i, n in enumerate('xyz')]
    rclpy.init()
    node = rclpy.create_node('garbage_camera')
    pub = node.create_publisher(PointCloud2, '/camera/points', qos_profile_system_default)
    k = 0
    try:
        while rclpy.ok():
            kind = KINDS[k % len(KINDS)]
            msg = PointCloud2(height=args.height, width=args.width, fields=fields,
                              is_bigendian=False, point_step=12, row_step=12 * args.width,
                              is_dense=False, data=data[kind])
            msg.header.frame_id = args.frame_id
            msg.header.stamp = node.get_clock().now().to_msg()
            pub.publish(msg)
            print(f'published {k} {kind}', flush=True)
            k += 1
            time.sleep(1.0 / args.rate)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
