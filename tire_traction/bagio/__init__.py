"""Bag storage for tire_traction: rosbag2 / MCAP reading (:mod:`.reader`) and writing
(:mod:`.writer`).  Storage only: topics, types, raw bytes, log times; no signal knowledge.

Only the reader and the errors are imported here; the writer is imported on demand.
"""

from .errors import (BagError, BagNotFound, BagUnreadable, EmptyBag, NotABag, TopicMissing,
                     TopicTypeMismatch, UnsupportedCompression)
from .reader import BagReader, RawMessage, TopicInfo, open_bag

__all__ = ['BagError', 'BagNotFound', 'NotABag', 'BagUnreadable', 'UnsupportedCompression',
           'EmptyBag', 'TopicMissing', 'TopicTypeMismatch', 'TopicInfo', 'RawMessage',
           'BagReader', 'open_bag']
