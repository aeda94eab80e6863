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


def run_one_performer_bridge(
    folder: Path, port: int, performer_url: str, seconds: float
) -> subprocess.Popen:
    """``lucy-bridge run`` of a studio of one virtual performer (``performer_url``) sending
    to 127.0.0.1:``port`` for ``seconds``, started in the background (text pipes); its
    config is ``folder/studio.toml``. The caller waits for it (``communicate``)."""
    config = folder / "studio.toml"
    config.write_text(
        f'[output]\naddress = "127.0.0.1"\nport = {port}\n'
        f'[[device]]\nname = "performer"\nurl = "{performer_url}"\n'
    )
    argv = [sys.executable, "-m", "lucy_live.bridge", "run", "--config", str(config)]
    argv += ["--seconds", str(seconds)]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
