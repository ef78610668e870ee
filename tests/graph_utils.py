"""Helpers for whole-graph tests: spin, call a service, collect messages."""

import time


def spin_until(node, predicate, timeout, step=0.05):
    """Spin ``node`` until ``predicate()`` is true or ``timeout`` seconds pass."""
    import rclpy
    executor = rclpy.executors.SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            executor.spin_once(timeout_sec=step)
        return predicate()
    finally:
        executor.remove_node(node)


class NoAnswer(TimeoutError):
    """A service was available but gave no answer (lost response, dead or busy server)."""


class ServiceClient:
    """One client of service ``name``, kept for several calls.

    A server answers a client only once it has discovered the client's response reader;
    a fresh client's first answer can be dropped under load (rmw_fastrtps waits the
    response writer's max_blocking_time, 100 ms, then logs "client will not receive
    response"). Once one answer arrived, later answers to the same client are not lost
    that way: warm a kept client up with an idempotent request before calls that must
    reach the server exactly once (``retries=0``).
    """

    def __init__(self, node, srv_type, name):
        self.node, self.name = node, name
        self.client = node.create_client(srv_type, name)

    def call(self, request, timeout=30.0, retries=2):
        """Send ``request`` and return the response (see :func:`call_service`)."""
        for attempt in range(retries + 1):
            if not spin_until(self.node, self.client.service_is_ready, timeout):
                raise TimeoutError(f'service {self.name} not available after {timeout} s')
            future = self.client.call_async(request)
            answered = spin_until(self.node, future.done, timeout)
            if answered and future.exception() is None and future.result() is not None:
                return future.result()
            if not answered:
                self.client.remove_pending_request(future)
            why = 'no answer' if not answered else (
                f'no result ({future.exception()!r})' if future.exception() else 'no result')
            self.node.get_logger().warning(f'{self.name}: {why} to request {attempt + 1} of '
                                           f'{retries + 1} within {timeout} s')
        raise NoAnswer(f'service {self.name} did not answer: {retries + 1} requests, '
                       f'{timeout} s each, got no response')

    def close(self):
        self.node.destroy_client(self.client)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def call_service(node, srv_type, name, request, timeout=30.0, retries=2):
    """Call service ``name`` once with a new client and return its response.

    Waits up to ``timeout`` s for the service, then up to ``timeout`` s for each
    answer. A lost answer (no response in time, or a future done without a result)
    is retried ``retries`` times with the same request, so use it only for idempotent
    requests; a call that must reach the server exactly once goes through a warmed-up
    :class:`ServiceClient` with ``retries=0``. Raises :class:`NoAnswer` (a TimeoutError)
    saying how many requests went unanswered, or TimeoutError when the service never
    appears.
    """
    with ServiceClient(node, srv_type, name) as client:
        return client.call(request, timeout, retries)


def send_probe_goal(node, client, goal, timeout=10.0, retries=2):
    """Send a probe ``goal`` through action ``client``; its goal handle once accepted.

    A probe is a goal the server refuses or finishes without moving anything (a push
    refused for its height), so resending it is harmless. The first goal response of a
    fresh client can be lost like a first service answer (see :class:`ServiceClient`):
    the server logs "failed to send response (timeout)" and the client waits forever.
    A response not here within ``timeout`` s is retried ``retries`` times; once one
    arrived, later goals of the same client are not lost that way.
    """
    for attempt in range(retries + 1):
        sent = client.send_goal_async(goal)
        if spin_until(node, sent.done, timeout):
            handle = sent.result()
            assert handle is not None and handle.accepted, 'probe goal rejected'
            return handle
        node.get_logger().warning(f'no goal response to probe {attempt + 1} of '
                                  f'{retries + 1} within {timeout} s')
    raise NoAnswer(f'action server gave no goal response to {retries + 1} probes, '
                   f'{timeout} s each')


#: A push refused for its height (0.5 m above the bin): a probe that moves nothing.
PROBE = ((0.0, 0.0, 0.5), (0.05, 0.0, 0.5))


def push_goal(start, end, frame='bin'):
    """An ``ExecutePush`` goal from ``start`` to ``end`` (x, y, z) in ``frame``."""
    from geometry_msgs.msg import Point
    from push_interfaces.action import ExecutePush
    goal = ExecutePush.Goal()
    goal.push.header.frame_id = frame
    goal.push.start = Point(x=float(start[0]), y=float(start[1]), z=float(start[2]))
    goal.push.end = Point(x=float(end[0]), y=float(end[1]), z=float(end[2]))
    return goal


def probe_result(node, client, timeout=30.0):
    """Send the :data:`PROBE` push through ``client`` (resent while its goal response is
    lost, :func:`send_probe_goal`); its ``ExecutePush`` result."""
    done = send_probe_goal(node, client, push_goal(*PROBE)).get_result_async()
    assert spin_until(node, done.done, timeout)
    return done.result().result


def wait_until_driver_has_joint_states(node, client, timeout=30.0):
    """Probe ``/execute_push`` (action ``client``) with :data:`PROBE` until driver_node
    has joint states: dry pushes are not possible on a live driver."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        message = probe_result(node, client).message
        if 'never received' not in message:
            # Refused for its height, after the joint states were found fresh.
            assert 'push height' in message, message
            return
        spin_until(node, lambda: False, 0.2)
    raise AssertionError('driver_node got no /joint_states')


def start_cycle(node, timeout=30.0):
    """Send ``/cell_cycle/start`` once; its response, or None when the answer was lost.

    Not retried: a second start of a running cycle is refused, not a new start. An
    answer lost to discovery under load (:class:`ServiceClient`) is judged by the caller
    from the cycle's state (its latched status or its diagnostics).
    """
    from std_srvs.srv import Trigger
    try:
        return call_service(node, Trigger, '/cell_cycle/start', Trigger.Request(),
                            timeout=timeout, retries=0)
    except NoAnswer:
        return None


def wait_for_driver_scene(node, timeout=90.0):
    """Call the sim driver's ``/capture`` until a segmented scene of its cloud arrives on
    ``/perception/objects`` (discovery done); that scene."""
    from push_interfaces.msg import SegmentedScene
    from std_srvs.srv import Trigger
    scenes = []
    sub = node.create_subscription(SegmentedScene, '/perception/objects', scenes.append, 10)
    try:
        deadline = time.monotonic() + timeout
        while not scenes and time.monotonic() < deadline:
            call_service(node, Trigger, '/capture', Trigger.Request())
            spin_until(node, lambda: scenes, 3.0)
        assert scenes, 'no /perception/objects scene of the driver cloud'
        return scenes[-1]
    finally:
        node.destroy_subscription(sub)


def collect_messages(node, msg_type, topic, count, timeout, qos=10):
    """Subscribe to ``topic`` and return the first ``count`` messages (or fewer on timeout)."""
    received = []
    sub = node.create_subscription(msg_type, topic, received.append, qos)
    try:
        spin_until(node, lambda: len(received) >= count, timeout)
        return list(received)
    finally:
        node.destroy_subscription(sub)
