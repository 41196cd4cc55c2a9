"""Errors of the bag package: each says what is wrong with which file, so a CLI can print it as is."""

from __future__ import annotations


class BagError(Exception):
    """Base class: a bag file cannot be read or written; the message names the file and the reason."""


class BagNotFoundError(BagError):
    """The file does not exist, is a directory, or cannot be opened for reading."""


class NotMcapError(BagError):
    """The file does not start with the MCAP magic bytes."""


class TruncatedBagError(BagError):
    """The file ends before its footer (e.g. the writer was killed); its complete chunks can be recovered."""

    def __init__(self, message: str, recoverable_messages: int = 0) -> None:
        super().__init__(message)
        self.recoverable_messages = recoverable_messages


class CorruptBagError(BagError):
    """A record of the file cannot be parsed, decompressed, or fails its CRC."""


class BagWriteError(BagError):
    """The bag cannot be created or written (unwritable path, full disk, closed writer)."""


class SchemaError(BagError):
    """A message definition (.msg) cannot be found or parsed."""
