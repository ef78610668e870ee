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


def call_service(node, srv_type, name, request, timeout=30.0, retries=2):
    """Call service ``name`` and return its response.

    Waits up to ``timeout`` s for the service, then up to ``timeout`` s for each
    answer. A lost answer (no response in time, or a future done without a result)
    is retried ``retries`` times with the same request; pass ``retries=0`` for a call
    that is not idempotent. Raises :class:`NoAnswer` (a TimeoutError) saying how many
    requests went unanswered, or TimeoutError when the service never appears.
    """
    client = node.create_client(srv_type, name)
    try:
        for attempt in range(retries + 1):
            if not spin_until(node, client.service_is_ready, timeout):
                raise TimeoutError(f'service {name} not available after {timeout} s')
            future = client.call_async(request)
            answered = spin_until(node, future.done, timeout)
            if answered and future.exception() is None and future.result() is not None:
                return future.result()
            if not answered:
                client.remove_pending_request(future)
            why = 'no answer' if not answered else (
                f'no result ({future.exception()!r})' if future.exception() else 'no result')
            node.get_logger().warning(f'{name}: {why} to request {attempt + 1} of '
                                      f'{retries + 1} within {timeout} s')
        raise NoAnswer(f'service {name} did not answer: {retries + 1} requests, '
                       f'{timeout} s each, got no response')
    finally:
        node.destroy_client(client)


def collect_messages(node, msg_type, topic, count, timeout, qos=10):
    """Subscribe to ``topic`` and return the first ``count`` messages (or fewer on timeout)."""
    received = []
    sub = node.create_subscription(msg_type, topic, received.append, qos)
    try:
        spin_until(node, lambda: len(received) >= count, timeout)
        return list(received)
    finally:
        node.destroy_subscription(sub)
