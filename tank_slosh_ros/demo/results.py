"""What the demo saw: the truth from the synthetic bag, the monitor's outputs, the lead times.

Times are seconds of the drive (``t = 0`` at its first truth sample).  The monitor's
``slosh/wrench`` carries the IMU sample's stamp; ``rollover/ltr`` and ``rollover/ttr`` (no
header) are placed on the drive's clock by their receive time less the median of
``receive - stamp`` over all wrench messages (the playback's and the node's latency, a
millisecond or two, are thus removed on average).  The result bag is logged on that clock
too, so it lines up with the input bag in Foxglove or PlotJuggler.

A level change is placed at the stamp its status carries (``StatusChange.stamp_ns``): the
sample at which the monitor raised it, so that a lead time is the estimator's, the same in
every run of the same drive, and not how long a busy host took to deliver it (one run on a
loaded host placed the first warning 160 ms late by its receive time, where the same drive's
replay and every other run put it on its sample).  The delivery is reported beside it:
``Alert.delay``, how much later than the wrench's median latency the status arrived.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tank_slosh_ros.demo.listener import OUTPUT_TOPICS, Received, StatusChange
from tank_slosh_ros.demo.processes import DemoError

__all__ = ['Alert', 'Estimated', 'Truth', 'alerts', 'estimated_outputs', 'read_truth',
           'write_result_bag']

TRUTH_LTR = '/truth/ltr'
TRUTH_WHEEL_LIFT = '/truth/wheel_lift'
RAISED = ('WARN', 'ERROR')
"""Levels that count as a warning of the driver."""


@dataclass(frozen=True)
class Truth:
    """Ground truth of the synthetic drive.

    Attributes:
        origin_ns: Bag time of ``t = 0`` (the first truth sample), ns.
        t: Sample times of ``ltr``, s.
        ltr: True load-transfer ratio.
        lifts: ``(t s, "group side")`` of each wheel lift-off, in time order.
    """

    origin_ns: int
    t: np.ndarray
    ltr: np.ndarray
    lifts: list[tuple[float, str]]


def read_truth(bag: Path) -> Truth:
    """Read ``/truth/ltr`` and ``/truth/wheel_lift`` of a ``tank-slosh synth`` bag.

    Raises:
        DemoError: If the bag has no ``/truth/ltr``.
    """
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic in (TRUTH_LTR, TRUTH_WHEEL_LIFT)]
        if not any(c.topic == TRUTH_LTR for c in conns):
            raise DemoError(f'{bag}: no {TRUTH_LTR} topic (not a tank-slosh synth bag)')
        times, ltr, lifts = [], [], []
        for conn, stamp, raw in reader.messages(conns):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == TRUTH_LTR:
                times.append(stamp)
                ltr.append(msg.data)
            else:
                lifts.append((stamp, msg.data))
    origin = times[0]
    return Truth(origin, (np.array(times) - origin) * 1e-9, np.array(ltr),
                 [((s - origin) * 1e-9, what) for s, what in lifts])


@dataclass
class Estimated:
    """The monitor's outputs on the drive's clock.

    Attributes:
        offset_ns: Median ``receive - stamp`` of the wrench messages, ns.
        wrench_t: Stamps of ``slosh/wrench``, s.
        force_y: Lateral force of the liquid, N.
        moment_x: Roll moment of the liquid, N·m.
        ltr_t, ltr: ``rollover/ltr`` messages.
        ttr_t, ttr: ``rollover/ttr`` messages, s (inf: none).
        changes: ``(t s, StatusChange)`` of each level change, ``t`` its status's stamp
            (the receive time less ``offset_ns`` for a status without one).
    """

    offset_ns: int
    wrench_t: np.ndarray
    force_y: np.ndarray
    moment_x: np.ndarray
    ltr_t: np.ndarray
    ltr: np.ndarray
    ttr_t: np.ndarray
    ttr: np.ndarray
    changes: list[tuple[float, StatusChange]] = field(default_factory=list)


def estimated_outputs(received: Sequence[Received], changes: Sequence[StatusChange], *,
                      origin_ns: int) -> Estimated:
    """Decode the recorded outputs and put them on the drive's clock.

    Raises:
        DemoError: If no ``slosh/wrench`` arrived (the monitor produced nothing).
    """
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    wrench = [(r.received_ns, store.deserialize_cdr(r.data, OUTPUT_TOPICS[r.topic]))
              for r in received if r.topic == '/slosh/wrench']
    if not wrench:
        raise DemoError('the monitor published no slosh/wrench: see monitor.log')
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in wrench])
    offset = int(np.median(np.array([r for r, _ in wrench]) - stamps))

    def on_clock(ns: int) -> float:
        return (ns - offset - origin_ns) * 1e-9

    def series(topic: str) -> tuple[np.ndarray, np.ndarray]:
        rows = [(on_clock(r.received_ns), store.deserialize_cdr(r.data, OUTPUT_TOPICS[topic]).data)
                for r in received if r.topic == topic]
        return (np.array([t for t, _ in rows]), np.array([v for _, v in rows]))

    def decided(change: StatusChange) -> float:
        if change.stamp_ns is None:
            return on_clock(change.received_ns)
        return (change.stamp_ns - origin_ns) * 1e-9

    ltr_t, ltr = series('/rollover/ltr')
    ttr_t, ttr = series('/rollover/ttr')
    return Estimated(offset, (stamps - origin_ns) * 1e-9,
                     np.array([m.wrench.force.y for _, m in wrench]),
                     np.array([m.wrench.torque.x for _, m in wrench]),
                     ltr_t, ltr, ttr_t, ttr,
                     [(decided(c), c) for c in changes])


@dataclass(frozen=True)
class Alert:
    """One raised level (WARN or ERROR) of the monitor.

    Attributes:
        level: ``WARN`` or ``ERROR``.
        start: When it was raised, s of the drive.
        end: When the level changed again, s (nan if it lasted to the end).
        ltr: LTR when raised.
        ttr: TTR when raised, s.
        lead: Time from ``start`` to the next truth wheel lift, s (nan if none follows).
        lift: That lift, ``"group side"`` ('' if none).
        delay: How much later than the wrench messages' median latency its status arrived,
            s (nan for a status without a stamp): the delivery's share of a live lead time.
    """

    level: str
    start: float
    end: float
    ltr: float
    ttr: float
    lead: float
    lift: str
    delay: float = math.nan


def alerts(estimated: Estimated, truth: Truth) -> list[Alert]:
    """Every WARN or ERROR the monitor raised, with its lead time before the next wheel lift."""
    out = []
    changes = estimated.changes
    for i, (t, change) in enumerate(changes):
        if change.level_name not in RAISED:
            continue
        end = changes[i + 1][0] if i + 1 < len(changes) else math.nan
        after = [(when, what) for when, what in truth.lifts if when >= t]
        lead, lift = (after[0][0] - t, after[0][1]) if after else (math.nan, '')
        delay = math.nan if change.stamp_ns is None else \
            (change.received_ns - estimated.offset_ns - change.stamp_ns) * 1e-9
        out.append(Alert(change.level_name, t, end, change.ltr, change.ttr, lead, lift, delay))
    return out


def write_result_bag(path: Path, received: Sequence[Received], *, offset_ns: int) -> Path:
    """Write the recorded outputs as a rosbag2 (version 9, MCAP) folder ``path``.

    Each message is logged at its receive time on the drive's clock (``received - offset``).
    The bag is written in a temporary folder beside ``path`` and renamed onto it when
    complete; an older ``path`` is replaced.

    Returns:
        ``path``.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f'.{path.name}.', suffix='.tmp', dir=path.parent))
    try:
        bag = tmp / path.name
        with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            conns = {topic: writer.add_connection(topic, msgtype, typestore=store)
                     for topic, msgtype in OUTPUT_TOPICS.items()}
            for r in sorted(received, key=lambda r: r.received_ns):
                writer.write(conns[r.topic], r.received_ns - offset_ns, r.data)
        if path.exists():
            os.replace(path, tmp / '.replaced')
        os.replace(bag, path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return path
