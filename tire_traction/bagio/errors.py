"""The errors of the bag I/O layer: :class:`BagError` and one subclass per way a bag can
fail, each also deriving from the matching built-in where one fits.

An error raised while a bag is read carries ``warnings``: what the reader had noticed about
the bag before it failed (a missing ``metadata.yaml``, a file not listed, a truncated file),
so that a command can print the causes before the error.
"""

from typing import Dict, Tuple

from ..errors import TireTractionError

__all__ = ['BagError', 'BagNotFound', 'NotABag', 'BagUnreadable', 'UnsupportedCompression',
           'EmptyBag', 'TopicMissing', 'TopicTypeMismatch', 'format_topics']


class BagError(TireTractionError):
    """Base class of every bag error (reading and writing)."""

    #: what the reader had noticed before the error (printed before it by the commands)
    warnings: Tuple[str, ...] = ()


class BagNotFound(BagError, FileNotFoundError):
    """The path does not exist."""


class NotABag(BagError):
    """The path exists but is neither a rosbag2 directory, an MCAP nor a rosbag2 sqlite3 file."""


class BagUnreadable(BagError):
    """The bag is damaged beyond the first record or uses an unsupported encoding."""


class UnsupportedCompression(BagUnreadable):
    """The bag is compressed (rosbag2 file or message compression) in a format or mode the
    reader cannot decompress (only zstd is)."""


class EmptyBag(BagError):
    """The bag (or a required topic in it) holds no messages."""


def format_topics(available: Dict[str, str]) -> str:
    if not available:
        return 'the bag has no topics'
    return 'topics in the bag: ' + ', '.join(f'{t} ({ty})' for t, ty in sorted(available.items()))


class TopicMissing(BagError, KeyError):
    """A required topic is not in the bag."""

    def __init__(self, topic: str, expected: Tuple[str, ...], available: Dict[str, str]):
        self.topic = topic
        self.expected = tuple(expected)
        self.available = dict(available)
        super().__init__(
            f'topic {topic} not found in the bag (expected type {" or ".join(self.expected)}); '
            f'{format_topics(self.available)}')

    def __str__(self):
        return self.args[0]


class TopicTypeMismatch(BagError, TypeError):
    """A required topic is recorded with a type that is not accepted."""

    def __init__(self, topic: str, expected: Tuple[str, ...], found: str,
                 available: Dict[str, str]):
        self.topic = topic
        self.expected = tuple(expected)
        self.found = found
        self.available = dict(available)
        super().__init__(
            f'topic {topic} has type {found}, expected {" or ".join(self.expected)}; '
            f'{format_topics(self.available)}')
