"""A recorded run, read from a bag: the three signals in log-time order (the reader's, as
rosbag2 plays a bag), decoded by the one decode path (:mod:`tire_traction.signals`), fed to a
consumer (the streaming segmenter, or arrays in memory).  Used by replay, calibrate and the
tests.

Memory is flat: no message is kept; the consumer is processed every few thousand samples.

Errors keep their causes: an :class:`~tire_traction.bagio.EmptyBag` for a topic without a
usable message names how many were skipped and why, and every error carries ``warnings``
(the reader's and the skip counts); the segmenter fed by :func:`stream_run` gets the run's
warnings as its ``input_warnings``, so a SegmentationError from its ``finish()`` carries them
too.
"""
from __future__ import annotations

import itertools
import sys
from array import array
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import numpy as np

from ..bagio import BagError, EmptyBag, open_bag
from ..config.node import DEFAULT_ROLLING_RADIUS_M
from ..errors import SignalError
from ..signals import SIGNAL_TYPES, Signal, WheelGroups, make_decoder, type_matches
from .segmentation import (FORCE, GROUND, TORQUE, WHEEL, SegmentationConfig,
                           StreamingSegmenter)

__all__ = ["RunTopics", "RunInfo", "stream_run", "read_run", "no_usable_messages"]

_LARGE_BAG_MESSAGES = 200_000
_LARGE_BAG_BYTES = 50_000_000


@dataclass(frozen=True)
class RunTopics:
    """Where the three signals are in a bag, and which JointState joints are the driven
    wheel(s) (empty: every joint, whose speeds must agree within 1 %).

    ``power_joints``: the joints whose T omega add up to the input power of the measured
    efficiency (empty: ``joints``); a tractor's slip comes from its rear wheels, its input
    power from every driven wheel (docs/tractor.md)."""

    wheel: str = "/wheel_speed"
    ground: str = "/ground_speed"
    force: str = "/drawbar_force"
    joints: Tuple[str, ...] = ()
    power_joints: Tuple[str, ...] = ()

    @classmethod
    def make(cls, wheel="/wheel_speed", ground="/ground_speed", force="/drawbar_force",
             joints=None, namespace: str = "", power_joints=None) -> "RunTopics":
        """Topics resolved against ``namespace`` (relative names get it prefixed) and
        ``joints`` (``power_joints``) from a list, a comma-separated string or None."""
        def names(j):
            if j is None:
                return ()
            if isinstance(j, str):
                return tuple(x.strip() for x in j.split(",") if x.strip())
            return tuple(j)
        return cls(*(resolve_topic(t, namespace) for t in (wheel, ground, force)),
                   names(joints), names(power_joints))


def resolve_topic(name: str, namespace: str = "") -> str:
    """A topic name as a ROS node in ``namespace`` resolves it: absolute names unchanged,
    relative ones prefixed with the namespace (``/`` when empty)."""
    name = name.strip()
    if name.startswith("/"):
        return name
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    return f"{ns}/{name}"


@dataclass
class RunInfo:
    """What reading a run found: the bag, its topics, what was skipped and why."""

    path: str
    storage: str
    messages_read: int
    truncated: bool
    bytes_read: int
    bytes_total: int
    topics: Dict[str, str]
    wheel_type: str
    ground_type: str
    warnings: List[str] = field(default_factory=list)
    #: topic -> {reason: count} of messages that carried no usable value
    skipped: Dict[str, Dict[str, int]] = field(default_factory=dict)
    #: rosbag2 compression undone while reading ('', 'zstd file', 'zstd message')
    compression: str = ""
    #: log times [ns] of the first and the last message of the three topics read (None: none)
    start_ns: Optional[int] = None
    end_ns: Optional[int] = None

    @property
    def duration_s(self) -> float:
        """[s] from the first to the last message read (0 without messages)."""
        return (self.end_ns - self.start_ns) / 1e9 if self.start_ns is not None else 0.0

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in ("path", "storage", "messages_read", "truncated",
                                               "topics", "wheel_type", "ground_type")}


class _Collector:
    """In-memory sink for :func:`read_run`: the segmenter's input interface, no processing."""

    def __init__(self):
        self._sig, self._t, self._v = array("b"), array("q"), array("d")

    def appenders(self):
        return self._sig.append, self._t.append, self._v.append

    def process(self):
        pass

    def count(self, code):
        return self._sig.count(code)


def _skip(skipped, warnings, topic, reason):
    d = skipped.setdefault(topic, {})
    d[reason] = d.get(reason, 0) + 1


def read_into(sink, path, topics: RunTopics, rolling_radius_m: float = DEFAULT_ROLLING_RADIUS_M,
              progress=None, process_every: int = 8192) -> RunInfo:
    """The one read loop: decode the three signals of the bag in log-time order into ``sink``
    (a :class:`StreamingSegmenter` or a collector), calling ``sink.process()`` every
    ``process_every`` messages (a multiple of 1024).  Returns the :class:`RunInfo`; raises
    BagError (EmptyBag when a topic has no usable message, with the reasons)."""
    add_sig, add_t, add_v = sink.appenders()
    skipped: Dict[str, Dict[str, int]] = {}
    warnings: List[str] = []
    groups = WheelGroups((topics.joints,) if topics.joints else (), rolling_radius=rolling_radius_m)
    power_groups = None
    if topics.power_joints and topics.joints and \
            tuple(topics.power_joints) != tuple(topics.joints):
        groups = WheelGroups((topics.joints, topics.power_joints),
                             rolling_radius=rolling_radius_m)
        power_groups = groups
    with open_bag(path) as bag:
        wtype = bag.require(topics.wheel, SIGNAL_TYPES[Signal.WHEEL], type_matches)
        gtype = bag.require(topics.ground, SIGNAL_TYPES[Signal.GROUND], type_matches)
        bag.require(topics.force, SIGNAL_TYPES[Signal.FORCE], type_matches)
        if len({topics.wheel, topics.ground, topics.force}) != 3:
            raise BagError("wheel, ground-speed and force topics must differ")
        dec_w = make_decoder(Signal.WHEEL, wtype, groups.joints)
        dec_g = make_decoder(Signal.GROUND, gtype)
        dec_f = make_decoder(Signal.FORCE, bag.topics[topics.force].msgtype)
        total = bag.message_count
        if total is not None and bag.topics:
            total = sum((bag.topics[t].count or 0) for t in (topics.wheel, topics.ground,
                                                             topics.force)
                        if t in bag.topics) or total
        show = progress
        if show is None:
            show = sys.stderr.isatty() or (total or 0) > _LARGE_BAG_MESSAGES \
                or bag.bytes_total > _LARGE_BAG_BYTES
        bar = None
        if show:
            from tqdm import tqdm
            bar = tqdm(total=total, unit="msg", unit_scale=True, file=sys.stderr,
                       desc="reading", leave=False, mininterval=0.5)
        k = 0
        wt, gt, ft = topics.wheel, topics.ground, topics.force
        nan = float("nan")
        stream = bag.messages((wt, gt, ft))
        first = next(stream, None)
        raw = first
        try:
            for raw in (itertools.chain((first,), stream) if first is not None else ()):
                t = raw.topic
                try:
                    if t == ft:
                        st, v = dec_f(raw.data)
                        add_sig(FORCE)
                        add_t(st or raw.log_time_ns)
                        add_v(v)
                    elif t == gt:
                        st, v = dec_g(raw.data)
                        add_sig(GROUND)
                        add_t(st or raw.log_time_ns)
                        add_v(v)
                    else:
                        r = dec_w(raw.data)
                        if power_groups is None:
                            (omega, power), = groups.split(r)
                        else:
                            (omega, _), (_, power) = groups.split(r)
                        st = r.stamp_ns or raw.log_time_ns
                        add_sig(WHEEL)
                        add_t(st)
                        add_v(omega)
                        if power == power:           # torque present (not NaN)
                            add_sig(TORQUE)
                            add_t(st)
                            add_v(power / omega if omega else nan)
                except SignalError as exc:
                    _skip(skipped, warnings, t, str(exc))
                k += 1
                if (k & 1023) == 0:
                    if bar is not None:
                        bar.update(1024)
                    if k % process_every == 0:
                        sink.process()
            sink.process()
        finally:
            if bar is not None:
                bar.update(k & 1023)
                bar.close()
        warnings = list(bag.warnings) + warnings
        for t, reasons in skipped.items():
            n = sum(reasons.values())
            detail = "; ".join(f"{c} × {r}" for r, c in sorted(reasons.items(),
                                                                   key=lambda x: -x[1])[:3])
            warnings.append(f"{t}: {n} message(s) without a usable value skipped ({detail})")
        info = RunInfo(path=str(path), storage=bag.storage, messages_read=bag.messages_read,
                       truncated=bag.truncated, bytes_read=bag.bytes_read,
                       bytes_total=bag.bytes_total, topics=bag.topic_types, wheel_type=wtype,
                       ground_type=gtype, warnings=warnings, skipped=skipped,
                       compression=bag.compression,
                       start_ns=None if first is None else first.log_time_ns,
                       end_ns=None if first is None else raw.log_time_ns)
        for code, topic in ((WHEEL, wt), (GROUND, gt), (FORCE, ft)):
            if sink.count(code) == 0:
                r = max(skipped[topic].items(), key=lambda x: x[1]) if topic in skipped \
                    else ("", 0)
                raise no_usable_messages(topic, bag.topics[topic].msgtype,
                                         sum(skipped.get(topic, {}).values()), r[0],
                                         bag.truncated, warnings)
        return info


def no_usable_messages(topic: str, msgtype: str, skipped: int = 0, example: str = "",
                       truncated: bool = False, warnings=()) -> EmptyBag:
    """The error of an input topic none of whose messages gave a value (``skipped`` of them
    could not be used, ``example`` one reason), as replay, calibrate and estimate report
    it; its ``warnings`` are printed before it."""
    why = f": {skipped} skipped, e.g. {example}" if skipped else \
        (" (bag truncated before any)" if truncated else "")
    err = EmptyBag(f"topic {topic} ({msgtype}) has no usable messages{why}")
    err.warnings = tuple(warnings)
    return err


def stream_run(path, topics: Optional[RunTopics] = None,
               config: Optional[SegmentationConfig] = None, progress=None):
    """Read a bag and segment it on the fly (flat memory, however long the bag).

    Returns ``(segmenter, info)``: a :class:`StreamingSegmenter` that has consumed the whole
    run (call its ``finish()`` for the SegmentationResult; it raises SegmentationError when
    no pass is usable, whose ``warnings`` are the run's and the segmenter's) and the
    :class:`RunInfo`.  Raises BagError (with ``warnings``).
    """
    cfg = config or SegmentationConfig()
    seg = StreamingSegmenter(cfg)
    info = read_into(seg, path, topics or RunTopics(), cfg.rolling_radius_m, progress)
    seg.input_warnings = list(info.warnings)    # a SegmentationError carries them
    return seg, info


def read_run(path, topics: Optional[RunTopics] = None,
             rolling_radius_m: float = DEFAULT_ROLLING_RADIUS_M, progress=None) -> dict:
    """The three signals of a bag as compact arrays (the same read loop as
    :func:`stream_run`; for callers that need the arrays).

    Returns a dict with 'force', 'ground', 'wheel', 'torque' as (stamps [ns], values)
    numpy arrays in log-time order (wheel omega [rad/s]; a TwistStamped wheel speed is
    divided by ``rolling_radius_m``), and 'info' (:class:`RunInfo`).
    """
    sink = _Collector()
    info = read_into(sink, path, topics or RunTopics(), rolling_radius_m, progress)
    sig = np.frombuffer(sink._sig, dtype=np.int8) if len(sink._sig) else np.zeros(0, np.int8)
    t = np.frombuffer(sink._t, dtype=np.int64) if len(sink._t) else np.zeros(0, np.int64)
    v = np.frombuffer(sink._v, dtype=np.float64) if len(sink._v) else np.zeros(0)
    out = {c.name.lower(): (t[sig == c], v[sig == c]) for c in Signal.segmented()}
    out["info"] = info
    return out
