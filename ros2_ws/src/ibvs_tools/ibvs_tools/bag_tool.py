"""``ibvs_bag``: list, summarise, echo, extract and plot an MCAP recording of the pipeline.

``info FILE`` (duration, topics with types, counts, rates, sizes); ``echo FILE TOPIC [--count N]``
(messages as readable fields; images and feature clouds summarised, as ``ibvs_inspect echo`` shows them);
``extract FILE TOPIC --csv OUT`` (one row a message: log time, stamp and every scalar field; the
key/values of a DiagnosticArray such as ``/ibvs/step`` as columns); ``plot FILE --key KEY [--topic T]
--out PNG`` (a numeric field or diagnostic key against the messages' header stamps, e.g. ``error_norm_px``
of ``/ibvs/step``; the line breaks where the topic was silent, e.g. between the pick and the place servo).
Messages are decoded with the installed message classes (``rclpy.serialization``).
"""
from __future__ import annotations

import argparse
import csv
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path

import yaml

from ibvs_tools.inspect_cli import SUMMARISED_TYPES, summarise, to_readable


def read_messages(path: Path, topics: Sequence[str] | None = None) -> Iterator[tuple[str, str, int, object]]:
    """``(topic, type, log_time_ns, message)`` of the recording, in log-time order."""
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message

    from ibvs_common.msg_definitions import message_class

    classes: dict[str, type] = {}
    with open(path, "rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages(topics=topics, log_time_order=True):
            if schema.name not in classes:
                classes[schema.name] = message_class(schema.name)
            yield channel.topic, schema.name, message.log_time, deserialize_message(message.data, classes[schema.name])


def info(path: Path) -> str:
    """The recording's summary."""
    from mcap.reader import make_reader

    with open(path, "rb") as stream:
        summary = make_reader(stream).get_summary()
    if summary is None or summary.statistics is None:
        return f"{path}: no summary (the recording was not finished)"
    stats = summary.statistics
    duration = (stats.message_end_time - stats.message_start_time) / 1e9
    lines = [f"{path}: {stats.message_count} messages, {duration:.2f} s, {path.stat().st_size / 1e6:.2f} MB"]
    for channel_id, channel in sorted(summary.channels.items(), key=lambda item: item[1].topic):
        count = stats.channel_message_counts.get(channel_id, 0)
        schema = summary.schemas[channel.schema_id]
        rate = count / duration if duration > 0 else 0.0
        lines.append(f"  {channel.topic} [{schema.name}, {schema.encoding}/{channel.message_encoding}]: "
                     f"{count} messages, {rate:.1f} Hz")
    return "\n".join(lines)


def flatten(value, prefix: str = "") -> dict[str, object]:
    """Scalar fields of a readable message as ``a.b.c`` columns (DiagnosticArray key/values by key)."""
    if isinstance(value, dict):
        if set(value) == {"header", "status"} and isinstance(value["status"], list):
            row = flatten(value["header"], "header.")
            for status in value["status"]:
                if isinstance(status, dict):
                    row |= {kv["key"]: kv["value"] for kv in status.get("values", []) if isinstance(kv, dict)}
            return row
        row = {}
        for key, item in value.items():
            row |= flatten(item, f"{prefix}{key}.")
        return row
    if isinstance(value, list):
        return {f"{prefix}{i}": v for i, v in enumerate(value) if not isinstance(v, (dict, list))}
    return {prefix.rstrip("."): value}


def rows(path: Path, topic: str) -> list[dict[str, object]]:
    """One flat row a message of ``topic``."""
    return [{"log_time_s": log_time / 1e9, **flatten(to_readable(msg))} for _, _, log_time, msg in
            read_messages(path, [topic])]


def message_time(row: dict[str, object]) -> float:
    """A row's time: its header stamp (s) where it has one, else its log time."""
    if "header.stamp.sec" in row and "header.stamp.nanosec" in row:
        return float(row["header.stamp.sec"]) + 1e-9 * float(row["header.stamp.nanosec"])
    return float(row["log_time_s"])


def plot_series(table: Sequence[dict[str, object]], keys: Sequence[str],
                gap_factor: float = 5.0) -> dict[str, tuple[list[float], list[float]]]:
    """Per key, the (time since the first message, value) points to draw, with a NaN between two messages
    further apart than ``gap_factor`` times the median period, so the line breaks there."""
    times = [message_time(row) for row in table]
    start = min(times)
    series: dict[str, tuple[list[float], list[float]]] = {}
    for key in keys:
        points = []
        for time_s, row in zip(times, table):
            try:
                points.append((time_s - start, float(row[key])))
            except (KeyError, TypeError, ValueError):
                continue
        if points:
            series[key] = broken_at_gaps([x for x, _ in points], [y for _, y in points], gap_factor)
    return series


def broken_at_gaps(xs: Sequence[float], ys: Sequence[float], gap_factor: float = 5.0) -> tuple[list[float], list[float]]:
    """The points with a NaN inserted between two further apart than ``gap_factor`` times the median step,
    so that a plotted line breaks where the data stopped."""
    steps = sorted(b - a for a, b in zip(xs, xs[1:]) if b > a)
    gap = gap_factor * steps[len(steps) // 2] if steps else float("inf")
    out_x: list[float] = []
    out_y: list[float] = []
    for x, y in zip(xs, ys):
        if out_x and x - out_x[-1] > gap:
            out_x.append(out_x[-1])
            out_y.append(float("nan"))
        out_x.append(float(x))
        out_y.append(float(y))
    return out_x, out_y


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog="ibvs_bag", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("info").add_argument("file", type=Path)
    echo = sub.add_parser("echo")
    echo.add_argument("file", type=Path)
    echo.add_argument("topic")
    echo.add_argument("--count", type=int, default=1)
    extract = sub.add_parser("extract")
    extract.add_argument("file", type=Path)
    extract.add_argument("topic")
    extract.add_argument("--csv", type=Path, required=True)
    plot = sub.add_parser("plot")
    plot.add_argument("file", type=Path)
    plot.add_argument("--topic", default="/ibvs/step")
    plot.add_argument("--key", action="append", help="field or diagnostic key (repeatable; default error_norm_px)")
    plot.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    if not args.file.is_file():
        parser.error(f"{args.file} not found")
    if args.command == "info":
        print(info(args.file))
        return 0
    if args.command == "echo":
        shown = 0
        for _, type_name, log_time, msg in read_messages(args.file, [args.topic]):
            print(f"# log time {log_time / 1e9:.6f}")
            print((summarise(type_name, msg) if type_name in SUMMARISED_TYPES else
                   yaml.safe_dump(to_readable(msg), sort_keys=False, width=120).rstrip()) + "\n---")
            shown += 1
            if shown >= args.count:
                break
        return 0 if shown else 1
    table = rows(args.file, args.topic)
    if not table:
        print(f"no messages on {args.topic} in {args.file}", file=sys.stderr)
        return 1
    if args.command == "extract":
        columns = list(dict.fromkeys(key for row in table for key in row))
        with open(args.csv, "w", newline="") as stream:
            writer = csv.DictWriter(stream, columns)
            writer.writeheader()
            writer.writerows(table)
        print(f"{len(table)} rows, {len(columns)} columns -> {args.csv}")
        return 0
    keys = args.key or ["error_norm_px"]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = plot_series(table, keys)
    figure, axis = plt.subplots(figsize=(9, 4))
    for key, (xs, ys) in series.items():
        axis.plot(xs, ys, label=key)
    axis.set(xlabel="time since the first message (s, header stamps)", ylabel=", ".join(keys),
             title=f"{args.topic} in {args.file.name}")
    axis.grid(True, alpha=0.3)
    axis.legend()
    figure.tight_layout()
    figure.savefig(args.out, dpi=90)
    print(f"{sum(len(xs) for xs, _ in series.values())} points of {list(series)} -> {args.out}")
    return 0 if series else 1


if __name__ == "__main__":
    sys.exit(main())
