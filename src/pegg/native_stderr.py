"""Log lines that compiled libraries (OpenVINO's C++ core and the absl / protobuf code of its
frontends, pybullet) write straight to file descriptor 2, past Python's ``sys.stderr``: held
while a call runs, shown once it succeeds (less the known noise), dropped when it fails, so that
a failure reaches the user as the one ``pegg:`` line its error becomes, not after C++ logs."""

from __future__ import annotations

import os
import re
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["NOISE", "held_native_stderr"]

#: Lines that say nothing to a user: pybullet's build time on its import, absl's notice
#: before its first log line, and the TensorFlow frontend's parse errors when OpenVINO tries it
#: on a file that is not TensorFlow's.
NOISE = re.compile(
    r"pybullet build time: "
    r"|WARNING: All log messages before absl::InitializeLog\(\) is called are written to STDERR"
    r"|.*text_format\.cc:\d+\] Error parsing text-format tensorflow\."
)


@contextmanager
def held_native_stderr() -> Iterator[None]:
    """Run the ``with`` block with file descriptor 2 redirected into a temporary file; when the
    block ends without an error, its lines that do not match :data:`NOISE` are written to
    ``sys.stderr``; when it raises, they are dropped and the error propagates.

    Process-wide while it runs (every thread's writes to descriptor 2 are held), so keep the
    block to the library call. Without a descriptor 2 (a detached process) it holds nothing."""
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:
        yield
        return
    succeeded = False
    with tempfile.TemporaryFile() as buffer:
        os.dup2(buffer.fileno(), 2)
        try:
            yield
            succeeded = True
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
        buffer.seek(0)
        text = buffer.read().decode("utf-8", errors="replace") if succeeded else ""
    shown = [line for line in text.splitlines(keepends=True) if not NOISE.match(line)]
    if shown:
        sys.stderr.write("".join(shown))
        sys.stderr.flush()
