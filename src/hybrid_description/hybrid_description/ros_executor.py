"""rclpy executors for the stack's nodes: a thread pool without Jazzy's busy loop, its drain.

rclpy 7.1.6 (Jazzy) ``MultiThreadedExecutor`` yields a callback it handed to its thread pool
again, without waiting, as long as no thread of the pool has started it (ros2/rclpy#1452, fixed
upstream by ros2/rclpy#1547); its spin loop then holds the GIL that the pool's threads need to
start it. :class:`PoolExecutor` hands a callback to the pool once and, yielded again before a
thread started it, waits for that start (at most :data:`QUEUED_WAIT`). Measured: the idle
trajectory_server beside the driver's 50 Hz joint_states took 86 to 95 % of a core, 5 to 6 %
with it; the idle driver node (docs/driver.md) likewise.
"""

from __future__ import annotations

import threading
import time
from typing import Any, Callable, Dict

import rclpy
import rclpy.executors

__all__ = ["QUEUED_WAIT", "PoolExecutor", "drain"]

#: Longest wait of the executor's spin for a thread of its pool to start a callback, s.
QUEUED_WAIT = 0.05


class PoolExecutor(rclpy.executors.MultiThreadedExecutor):
    """rclpy's ``MultiThreadedExecutor`` without its busy loop on callbacks not yet started."""

    def __init__(self, num_threads: int, context: Any) -> None:
        super().__init__(num_threads=num_threads, context=context)
        self._queued: Dict[Any, threading.Event] = {}
        self._queued_lock = threading.Lock()

    def _spin_once_impl(
        self, timeout_sec: Any = None, wait_condition: Callable[[], bool] = lambda: False
    ) -> None:
        try:
            handler, _, _ = self.wait_for_ready_callbacks(timeout_sec, None, wait_condition)
        except (
            rclpy.executors.ExternalShutdownException,
            rclpy.executors.ShutdownException,
            rclpy.executors.TimeoutException,
            rclpy.executors.ConditionReachedException,
        ):
            return
        with self._queued_lock:
            started = self._queued.get(handler)
            queued = started is not None
            if started is None:
                started = self._queued[handler] = threading.Event()
        if queued:  # handed to the pool already: wait for a thread to take it
            started.wait(QUEUED_WAIT)
            return

        def run() -> None:
            with self._queued_lock:
                self._queued.pop(handler, None)
            started.set()
            handler()

        self._executor.submit(run)
        self._futures.append(handler)
        for future in self._futures[:]:
            if future.done():
                self._futures.remove(future)
                future.result()  # raise any exceptions


def drain(executor: rclpy.executors.Executor, timeout: float) -> None:
    """Wait (bounded) for the callbacks handed to the executor's threads, fetch their errors.

    Jazzy's ``MultiThreadedExecutor.shutdown`` does not wait for them; one still running when
    the node is destroyed fails, and rclpy prints its exception bare at exit.
    """
    deadline = time.monotonic() + timeout
    pending = list(getattr(executor, "_futures", []))
    pending += [task for task, _, _ in list(getattr(executor, "_tasks", []))]
    for future in pending:
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.005)
        if future.done():
            future.exception()  # fetched: nothing printed at exit
