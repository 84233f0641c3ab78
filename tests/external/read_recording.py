#!/usr/bin/env python3
"""Reads a run's recordings the way someone outside quadmpc would: with the
PyPI `mcap` reader and `mcap-protobuf-support`'s decoder, from nothing but
the schemas in the file. Checks each recordings/*.mcap of RUN_DIR against
itself (its summary), the flight's telemetry CSV and metrics.json.

    python3 tests/external/read_recording.py RUN_DIR

Exits 1 naming the first mismatch; 2 when the readers are not installed
(`python3 -m pip install mcap mcap-protobuf-support protobuf`).
"""

import csv
import json
import sys
from collections import Counter, defaultdict
from pathlib import Path

try:
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory
except ImportError as e:
    print(f"read_recording.py: {e} (pip install mcap mcap-protobuf-support protobuf)")
    sys.exit(2)

# The plant publishes these once per tick, 0..=ticks (tf: one pose per true state).
PLANT = ["quadmpc/tick", "quadmpc/true-state", "quadmpc/sensor"]
# The services answer each tick, 0..ticks; the answer to the state after the
# last interval races with the launcher's Stop and may be missing.
ANSWERS = [
    "quadmpc/setpoint",
    "quadmpc/attitude-command",
    "quadmpc/estimate",
    "quadmpc/parameters",
]
CHANNELS = 17


class Mismatch(Exception):
    pass


def check(ok, what):
    if not ok:
        raise Mismatch(what)


def by_tick(messages, topic, ticks):
    """Checks the one-per-tick rule; the messages by tick."""
    seen = [m.tick for m in messages[topic]]
    if topic in PLANT:
        check(seen == list(range(ticks + 1)), f"{topic}: ticks {seen[:3]}..{seen[-3:]}, not 0..={ticks}")
    else:
        whole = list(range(ticks))
        check(
            seen in (whole, whole + [ticks]),
            f"{topic}: {len(seen)} messages, not one per tick 0..{ticks} (and at most one for tick {ticks})",
        )
    return {m.tick: m for m in messages[topic]}


def read(path, run):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        check(summary is not None, "no summary: the recording was not finished")
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        messages = defaultdict(list)
        counts = Counter()
        log_times = []
        for _schema, channel, message, decoded in reader.iter_decoded_messages():
            messages[channel.topic].append(decoded)
            counts[channel.id] += 1
            log_times.append(message.log_time)
    check(len(summary.channels) == CHANNELS, f"{len(summary.channels)} channels, not {CHANNELS}")
    stats = summary.statistics
    check(stats.message_count == sum(counts.values()),
          f"statistics say {stats.message_count} messages, the file holds {sum(counts.values())}")
    check(stats.channel_count == len(summary.channels), "statistics: channel count")
    for cid, channel in summary.channels.items():
        said = stats.channel_message_counts.get(cid, 0)
        check(said == counts[cid], f"{channel.topic}: statistics say {said}, the file holds {counts[cid]}")
    check((stats.message_start_time, stats.message_end_time) == (min(log_times), max(log_times)),
          "statistics: start and end time")

    flight = metadata["quadmpc.flight"]
    ticks = int(flight["ticks"])
    ts = float(flight["ts_s"])
    check(metadata["quadmpc.losses"]["total"] == "0", f"lost {metadata['quadmpc.losses']}")
    rows = list(csv.DictReader(open(run / "telemetry" / f"{path.stem}.csv", newline="")))
    check(len(rows) == ticks, f"{len(rows)} telemetry rows, not {ticks}")
    col = lambda k, name: float(rows[k][name])

    truth = by_tick(messages, "quadmpc/true-state", ticks)
    tick = by_tick(messages, "quadmpc/tick", ticks)
    sensor = by_tick(messages, "quadmpc/sensor", ticks)
    setpoint = by_tick(messages, "quadmpc/setpoint", ticks)
    attitude = by_tick(messages, "quadmpc/attitude-command", ticks)
    estimate = by_tick(messages, "quadmpc/estimate", ticks)
    parameters = by_tick(messages, "quadmpc/parameters", ticks)
    check(len(messages["tf"]) == ticks + 1, f"tf: {len(messages['tf'])} poses, not {ticks + 1}")
    answers = Counter((a.tick, a.controller_id) for a in messages["quadmpc/actuator-command"])
    iterations = {(a.tick, a.controller_id): a.iterations for a in messages["quadmpc/actuator-command"]}
    # Row k: the state at tick k, the command applied after it (with tick k + 1).
    for k in range(ticks):
        pairs = [
            ("tick sim_time_s", tick[k].sim_time_s, col(k, "t_s")),
            ("true-state position[2]", truth[k].position[2], col(k, "z_m")),
            ("true-state attitude[0]", truth[k].attitude[0], col(k, "roll_rad")),
            ("sensor applied[0]", sensor[k + 1].applied[0], col(k, "u1_n")),
            ("setpoint position[0]", setpoint[k].position[0], col(k, "ref_x_m")),
            ("attitude-command thrust", attitude[k].thrust, col(k, "cmd_thrust_n")),
            ("estimate position[1]", estimate[k].position[1], col(k, "est_y_m")),
            ("parameters mass_kg", parameters[k].mass_kg, col(k, "mass_estimate_kg")),
            ("tf translation.z", messages["tf"][k].translation.z, col(k, "z_m")),
            ("reference-path x", messages["reference-path"][0].poses[k].position.x, col(k, "ref_x_m")),
            ("flown-path y", messages["flown-path"][0].poses[k].position.y, col(k, "y_m")),
        ]
        for name, recorded, written in pairs:
            check(recorded == written, f"tick {k}: {name} {recorded!r} in the recording, {written!r} in the CSV")
        check(abs(tick[k].sim_time_s - k * ts) < 1e-9, f"tick {k} at {tick[k].sim_time_s} s")
        flew = int(rows[k]["controller_id"])
        if flew != 0:
            check(answers[(k, flew)] == 1, f"tick {k}: {answers[(k, flew)]} answers of controller {flew}")
            check(iterations[(k, flew)] == int(rows[k]["solver_iterations"]), f"tick {k}: solver iterations")

    services = next(s for s in run_metrics(run)["services"] if s["flight"] == flight["flight"])
    plant = [s for s in messages["quadmpc/status"] if s.service == 3]
    check(plant and all(s.pid == services["services"]["plant"]["pid"] for s in plant),
          "quadmpc/status: the plant's pid is not that of metrics.json")
    flown = {int(r["controller_id"]) for r in rows} - {0}
    handed = {h.to_controller for h in messages["quadmpc/handover"]}
    check(handed == flown, f"quadmpc/handover: to {sorted(handed)}, the CSV flew {sorted(flown)}")
    check(messages["quadmpc/control"][-1].command == 2, "quadmpc/control: the last command is not Stop")
    for topic in ["quadmpc/swap-request", "quadmpc/swap-reply"]:
        check(not messages[topic], f"{topic}: messages in a flight nobody asked to swap")
    recorded = [(e.kind, e.at_s) for e in messages["quadmpc/events"]]
    expected = [(e["kind"], e["at_s"]) for e in run_metrics(run)["events"] if e["flight"] == flight["flight"]]
    check(recorded == expected, f"quadmpc/events: {recorded}, metrics.json: {expected}")
    said = services["recording"]
    check((said["messages"], said["bytes"]) == (sum(counts.values()), path.stat().st_size),
          f"metrics.json's recording {said}")
    return sum(counts.values())


def run_metrics(run):
    return json.loads((run / "metrics.json").read_text())


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        sys.exit(2)
    run = Path(sys.argv[1])
    files = sorted((run / "recordings").glob("*.mcap"))
    if not files:
        print(f"read_recording.py: no recordings in {run / 'recordings'}")
        sys.exit(1)
    for path in files:
        try:
            n = read(path, run)
        except Mismatch as e:
            print(f"read_recording.py: {path}: {e}")
            sys.exit(1)
        print(f"{path.name}: {n} messages agree with the telemetry and metrics.json")


if __name__ == "__main__":
    main()
