"""Every node executable's `main()`: start, spin until Ctrl-C or SIGTERM, stop within a deadline.

A node process that is told to stop must end even when the middleware's teardown does not: Fast DDS
2.14 has been seen to deadlock in a participant's destruction while holding the GIL (README, "Known
issues"), and a `ros2 run` user has no supervisor to kill what is left. So:

- rclpy's own signal handlers are not installed (`SignalHandlerOptions.NO`). SIGINT and SIGTERM set a
  stop request and arm the deadline below; the spin loop ends at its next turn (it wakes at least every
  `spinning.SPIN_TIMEOUT`), after the callback in progress has returned. Nothing is raised into the
  middle of a callback: a KeyboardInterrupt there (Python's own SIGINT behaviour, used here before) once
  left the recorder's last MCAP record half written (length 0) in the chunk that `close()` then wrote,
  a file rosbags could not read (CI, test_interfaces_dds). rclpy's handlers would shut the context down
  from a thread of their own while the main thread is still in the middle of a callback; that thread
  also raced the executor's teardown (a write to a freed guard condition, session 4). Handled in the
  main thread, a stop always runs in one order: leave the spin loop, finish the node's work, destroy the
  node, shut rclpy down.
- At the stop request, a watchdog of `faulthandler` (a C thread: it needs no GIL) is armed: if the
  process is still there `STOP_DEADLINE` s later (a callback that never returns, a teardown that
  deadlocks), it prints every thread's stack to stderr and exits with status 1. A second Ctrl-C during
  the stop is ignored; the deadline stands.
"""

from __future__ import annotations

import contextlib
import faulthandler
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

import rclpy
from rclpy.exceptions import InvalidNamespaceException, InvalidNodeNameException, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from hoap3_walk.nodes.spinning import EXECUTORS, spin

STOP_DEADLINE = 4.5  # s from the stop to the end of the process, whatever the middleware does
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
# What a node may raise while it starts, for bad parameters or files: the reason is logged, status 1.
START_ERRORS: tuple[type[BaseException], ...] = (
    OSError,
    ValueError,
    ParameterException,
    InvalidNodeNameException,
    InvalidNamespaceException,
)

N = TypeVar("N", bound=Node)


STOP_REQUESTED = threading.Event()  # set by the first SIGINT or SIGTERM


def _stop_requested(_signum: int, _frame: Any) -> None:
    STOP_REQUESTED.set()
    arm_stop_deadline()


def install_stop_handlers() -> None:
    """SIGINT and SIGTERM request the stop (the spin loop's next turn ends it) and arm its deadline."""
    for signum in STOP_SIGNALS:
        signal.signal(signum, _stop_requested)


_armed = False


def arm_stop_deadline(deadline: float = STOP_DEADLINE) -> None:
    """From now on the process ends within `deadline` s: ignore further stop signals, arm the watchdog.

    Only the first call arms it (a later one must not push the deadline back).
    """
    global _armed
    if _armed:
        return
    _armed = True
    for signum in STOP_SIGNALS:
        signal.signal(signum, signal.SIG_IGN)
    faulthandler.dump_traceback_later(deadline, exit=True, file=sys.__stderr__)


@contextlib.contextmanager
def teardown_deadline(deadline: float = STOP_DEADLINE) -> Iterator[None]:
    """A middleware teardown inside ends the process within `deadline` s if it hangs (stacks, status 1).

    For processes that tear a node down and go on (a command's node): what they printed is flushed first
    (the watchdog exits with `_exit`), stop signals are ignored meanwhile, and both are undone after it.
    """
    sys.stdout.flush()
    sys.stderr.flush()
    handlers = {signum: signal.signal(signum, signal.SIG_IGN) for signum in STOP_SIGNALS}
    faulthandler.dump_traceback_later(deadline, exit=True, file=sys.__stderr__)
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()
        for signum, handler in handlers.items():
            signal.signal(signum, handler)


def run(
    make_node: Callable[[], N],
    args: list[str] | None = None,
    *,
    name: str,
    until: Callable[[N], Future | None] | None = None,
    kinds: tuple[str, ...] = EXECUTORS,
    finish: Callable[[N], int | None] | None = None,
    errors: tuple[type[BaseException], ...] = START_ERRORS,
) -> int:
    """Run the node `make_node()` until Ctrl-C, SIGTERM or `until(node)` is done; return the exit status.

    Args:
        make_node: builds the node (after rclpy.init); an exception of `errors` is a bad parameter or
            file: its message is logged as fatal and the status is 1, with no traceback.
        args: command-line arguments for rclpy (the `--ros-args` part), None: sys.argv.
        name: logger name for errors raised before the node exists.
        until: the future that ends the spin loop when done (the player's end of file).
        kinds: the executors the node's read-only `executor` parameter may choose, default first.
        finish: the node's last work before it is destroyed (close a file); a non-zero int it returns is
            the status.
        errors: the exception types that mean bad input at start-up.

    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    install_stop_handlers()
    node: N | None = None
    status = 0
    try:
        node = make_node()
        spin(
            node,
            until=until(node) if until else None,
            kinds=kinds,
            on_stop=arm_stop_deadline,
            stopping=STOP_REQUESTED.is_set,
        )
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except errors as error:
        rclpy.logging.get_logger(name).fatal(str(error))
        status = 1
    finally:
        arm_stop_deadline()  # again, if the node never spun: the rest must not hang either
        if node is not None:
            if finish is not None:
                finished = finish(node)
                status = max(status, finished if isinstance(finished, int) else 0)
            node.destroy_node()
        rclpy.try_shutdown()
    return status
