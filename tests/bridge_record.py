"""One way for tests to record a real take: the bridge's own ``record`` command, run by
this interpreter in a subprocess (no project import, so Blender-side tests may use it)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


def record_take(source: str, out: Path, seconds: float, timeout: float = 180) -> Path:
    """``lucy-bridge record --source SOURCE --out OUT --seconds SECONDS --quiet-network``;
    returns ``out``. Fails the test with the command's output when it exits non-zero."""
    argv = [sys.executable, "-m", "lucy_live.bridge", "record", "--source", source]
    argv += ["--out", str(out), "--seconds", str(seconds), "--quiet-network"]
    result = subprocess.run(argv, capture_output=True, text=True, timeout=timeout, check=False)
    assert result.returncode == 0, f"{' '.join(argv[2:])}: {result.stderr}{result.stdout}"
    return Path(out)
