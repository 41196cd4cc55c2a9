"""Reading single key presses from a terminal: raw input mode that is always put back.

The input side is made raw (no line editing, no echo, no signal keys: Ctrl-C and Ctrl-D arrive as the
bytes 0x03 / 0x04, so the caller can send a last zero command before quitting, as
teleop_twist_keyboard does), the output side is left alone so that a newline still starts a new line.
`with RawTerminal(fd):` restores the saved settings on every way out: normal exit, exception, or
KeyboardInterrupt.
"""

from __future__ import annotations

import errno
import os
import select
import termios

# termios.tcgetattr() list indices
IFLAG, OFLAG, CFLAG, LFLAG, ISPEED, OSPEED, CC = range(7)


class NotATerminalError(OSError):
    """The file descriptor is not a terminal (a pipe, a file, /dev/null)."""


class RawTerminal:
    """A context manager putting terminal `fd` into raw input mode and restoring it on exit."""

    def __init__(self, fd: int) -> None:
        """Check that `fd` is a terminal.

        Raises:
            NotATerminalError: it is not.

        """
        if not os.isatty(fd):
            raise NotATerminalError(f"file descriptor {fd} is not a terminal")
        self.fd = fd
        self.saved: list | None = None

    def __enter__(self) -> RawTerminal:
        """Save the settings and switch to raw input."""
        self.saved = termios.tcgetattr(self.fd)
        mode = termios.tcgetattr(self.fd)
        mode[LFLAG] &= ~(termios.ICANON | termios.ECHO | termios.ISIG | termios.IEXTEN)
        mode[IFLAG] &= ~(termios.IXON | termios.ICRNL | termios.INLCR | termios.IGNCR)
        mode[CC][termios.VMIN] = 1
        mode[CC][termios.VTIME] = 0
        # TCSADRAIN, not TCSAFLUSH: keys typed while the program started are kept, not thrown away
        termios.tcsetattr(self.fd, termios.TCSADRAIN, mode)
        return self

    def __exit__(self, *exc_info: object) -> None:
        """Put the saved settings back."""
        self.restore()

    def restore(self) -> None:
        """Put the saved settings back (idempotent)."""
        if self.saved is not None:
            termios.tcsetattr(self.fd, termios.TCSADRAIN, self.saved)
            self.saved = None

    def read_keys(self, timeout: float = 0.0) -> str | None:
        """The keys pressed so far, waiting up to `timeout` (s) for one; "" if none, None at end of input."""
        ready, _, _ = select.select([self.fd], [], [], timeout)
        if not ready:
            return ""
        try:
            data = os.read(self.fd, 256)
        except OSError as error:
            if error.errno == errno.EIO:  # a pty whose other side closed
                return None
            raise
        if not data:
            return None  # the terminal went away (hang-up) or stdin reached its end
        return data.decode("utf-8", errors="replace")
