"""`awda link dump FILE`: prints each frame of a byte stream (e.g. a captured link) as JSON."""

from __future__ import annotations

import argparse
import json
import sys


def register(sub: argparse._SubParsersAction) -> None:
    """Adds `awda link`."""
    link = sub.add_parser("link", help="inspect robot-link byte streams")
    actions = link.add_subparsers(dest="link_command", required=True)
    dump = actions.add_parser("dump", help="print every frame of a stream as JSON lines")
    dump.add_argument("file", help="file of COBS frames, or - for standard input")
    dump.set_defaults(func=dump_frames)


def dump_frames(args: argparse.Namespace) -> int:
    """Prints each frame as a JSON line; a bad frame prints its error and reading goes on."""
    from awda.link.framing import FrameError, FrameStream, Truncated, decode_frame
    from awda.link.messages import MESSAGE

    stream = sys.stdin.buffer if args.file == "-" else open(args.file, "rb")  # noqa: SIM115
    frames = FrameStream(stream)
    status = 0
    while True:
        try:
            frame = frames.read_frame()
            if frame is None:
                return status
            print(json.dumps(MESSAGE.to_json(decode_frame(frame))))
        except FrameError as e:
            print(json.dumps({"error": type(e).__name__, "detail": str(e)}))
            status = 1
            if isinstance(e, Truncated) and frames.reader.pending:
                return status  # the stream ended inside a frame
