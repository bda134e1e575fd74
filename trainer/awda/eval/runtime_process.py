"""A running `awda-run` process spoken to over stdio, with timeouts and typed faults.

A reader thread decodes frames into a queue, so a hung runtime is a timeout rather than
a blocked evaluation; a dead one is a crash; undecodable bytes are garbage.
"""

from __future__ import annotations

import os
import queue
import shutil
import subprocess
import threading
from pathlib import Path

from awda.link.framing import FrameError, FrameStream, encode_frame
from awda.link.messages import Error, ErrorCode, Message

REPO = Path(__file__).resolve().parents[3]
DEFAULT_PROFILE = REPO / "profiles" / "metaworld-sawyer.toml"


class RuntimeFault(RuntimeError):
    """The runtime misbehaved; `reason` is the failure reason recorded for the episode."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason
        self.detail = detail


def find_runtime(explicit: str | None = None) -> Path:
    """The `awda-run` binary: explicit path, $AWDA_RUN, cargo target folders, then PATH.

    An explicit path is taken as given: one that is not an executable file is an error,
    never a reason to run another binary found elsewhere."""
    if explicit:
        if Path(explicit).is_file() and os.access(explicit, os.X_OK):
            return Path(explicit)
        raise FileNotFoundError(
            f"--runtime {explicit}: no awda-run there; build it with "
            "`cargo build --release -p awda-run` (target/release/awda-run)"
        )
    candidates = [os.environ.get("AWDA_RUN")]
    target = os.environ.get("CARGO_TARGET_DIR")
    if target:
        candidates.append(str(Path(target) / "release" / "awda-run"))
    candidates.append(str(REPO / "target" / "release" / "awda-run"))
    candidates.append(shutil.which("awda-run"))
    for c in candidates:
        if c and Path(c).is_file() and os.access(c, os.X_OK):
            return Path(c)
    raise FileNotFoundError(
        "awda-run not found: build it (cargo build --release -p awda-run), or pass "
        "--runtime PATH / set AWDA_RUN"
    )


class RuntimeLink:
    """One `awda-run` child process; `send` a message, `recv` the next one with a timeout."""

    def __init__(self, argv: list[str], stderr_path: Path | None = None) -> None:
        self.argv = argv
        self.stderr_path = stderr_path
        self._err = open(stderr_path, "ab") if stderr_path else subprocess.DEVNULL  # noqa: SIM115
        self.proc = subprocess.Popen(
            argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._err, bufsize=0
        )
        self._inbox: queue.Queue[Message | Exception | None] = queue.Queue()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        stream = FrameStream(self.proc.stdout)
        while True:
            try:
                msg = stream.read_message()
            except FrameError as e:
                self._inbox.put(e)
                continue
            except (OSError, ValueError) as e:
                self._inbox.put(e)
                return
            self._inbox.put(msg)
            if msg is None:
                return

    def send(self, msg: Message) -> None:
        """Write one frame; a closed pipe is a crash."""
        try:
            self.proc.stdin.write(encode_frame(msg))
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError, ValueError) as e:
            raise RuntimeFault("runtime_crash", f"write failed ({e}); {self._exit()}") from e

    def recv(self, timeout: float) -> Message:
        """The next message; raises `RuntimeFault` on hang, crash, garbage or an Error."""
        try:
            item = self._inbox.get(timeout=timeout)
        except queue.Empty:
            raise RuntimeFault("runtime_hang", f"no answer within {timeout:g} s") from None
        if item is None:
            raise RuntimeFault("runtime_crash", f"stream closed; {self._exit()}")
        if isinstance(item, FrameError):
            raise RuntimeFault("runtime_garbage", f"{type(item).__name__}: {item}")
        if isinstance(item, Exception):
            raise RuntimeFault("runtime_crash", f"read failed ({item}); {self._exit()}")
        if isinstance(item, Error):
            # the runtime's watchdog stopped the episode (the robot side was too slow)
            reason = "watchdog_stop" if item.code is ErrorCode.TIMEOUT else "runtime_error"
            raise RuntimeFault(reason, f"{item.code.value}: {item.text}")
        return item

    def expect(self, kind: type, timeout: float) -> Message:
        """`recv`, insisting on a message type (anything else is a protocol fault)."""
        msg = self.recv(timeout)
        if not isinstance(msg, kind):
            raise RuntimeFault(
                "runtime_protocol", f"expected {kind.__name__}, got {type(msg).__name__}"
            )
        return msg

    def _exit(self) -> str:
        try:
            code = self.proc.wait(timeout=2.0)
        except subprocess.TimeoutExpired:
            return "process still running"
        return f"exit status {code}{self._stderr_tail()}"

    def _stderr_tail(self, limit: int = 300) -> str:
        """The end of the runtime's stderr log, to say why it died."""
        if self.stderr_path is None or not Path(self.stderr_path).exists():
            return ""
        tail = Path(self.stderr_path).read_bytes()[-limit:].decode(errors="replace").strip()
        return f"; stderr: ...{tail}" if tail else ""

    @property
    def alive(self) -> bool:
        return self.proc.poll() is None

    def close(self, grace: float = 2.0) -> None:
        """Close stdin, wait briefly, then kill this child (only it)."""
        try:
            if self.proc.stdin and not self.proc.stdin.closed:
                self.proc.stdin.close()
        except OSError:
            pass
        try:
            self.proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=grace)
        if self._err is not subprocess.DEVNULL:
            self._err.close()
