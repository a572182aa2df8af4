"""`hwall report`: a session's report again, from its recording.npz or from a rosbag.

Argument parsing only (no heavy imports until it runs); the report is hwall_py.session.report.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

DEFAULT_CONTACT_THRESHOLD_N = 3.0  # the report's default (report.DEFAULT_CONTACT_THRESHOLD_N reads it)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("recording", type=Path, nargs="?", help="a recording.npz (the session runner's)")
    source.add_argument("--bag", type=Path, help="a rosbag of the session (session.launch record:=true)")
    parser.add_argument("--report-dir", type=Path, help="default: the recording's or the bag's folder")
    parser.add_argument("--contact-threshold-n", type=float,
                        help="the controller's contact threshold (default: the recording's, else "
                             f"{DEFAULT_CONTACT_THRESHOLD_N:g} N)")


def run(args: argparse.Namespace) -> int:
    """The report of a recording.npz or of a bag (exit 2 when it cannot be read)."""
    if args.contact_threshold_n is not None and not (args.contact_threshold_n > 0 and
                                                     math.isfinite(args.contact_threshold_n)):
        print(f"report: --contact-threshold-n must be a positive number of newtons, not {args.contact_threshold_n}",
              file=sys.stderr)
        return 2
    source = args.bag if args.bag is not None else args.recording
    from hwall_py.session.record import Recording
    from hwall_py.session.report import write_report

    try:
        if args.bag is not None:
            from hwall_py.session.bag import read_bag

            recording = read_bag(args.bag, args.contact_threshold_n)
        else:
            recording = Recording.load(args.recording)
            if args.contact_threshold_n is not None:
                recording.meta.update(contact_threshold_n=args.contact_threshold_n,
                                      threshold_source="given on the command line")
    except (FileNotFoundError, ValueError) as error:
        print(f"report: {error}", file=sys.stderr)
        return 2
    if recording.rows("status") == 0:
        print(f"report: {source} holds no /hwall/status message: nothing to report", file=sys.stderr)
        return 2
    write_report(recording, args.report_dir or source.parent)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Report of a recorded hwall session (recording.npz or a rosbag).")
    add_arguments(parser)
    return run(parser.parse_args(argv))
