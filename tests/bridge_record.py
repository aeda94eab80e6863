"""One way for tests to record a real take: the bridge's own ``record`` command, run by
this interpreter in a subprocess (no project import, so Blender-side tests may use it)."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

# A bridge a test ends itself (``stream_until``) runs at most this long on its own: a
# safety net should the test process die before ending it.
UNTIL_ENDED_S = 300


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
    config is ``folder/studio.toml``. The caller waits for it (``communicate``), or gives
    ``seconds=UNTIL_ENDED_S`` and lets :func:`stream_until` end it."""
    config = folder / "studio.toml"
    config.write_text(
        f'[output]\naddress = "127.0.0.1"\nport = {port}\n'
        f'[[device]]\nname = "performer"\nurl = "{performer_url}"\n'
    )
    argv = [sys.executable, "-m", "lucy_live.bridge", "run", "--config", str(config)]
    argv += ["--seconds", str(seconds)]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def stream_until(
    process: subprocess.Popen,
    step: Callable[[], object],
    enough: Callable[[], bool],
    what: str,
    seconds: float = 120,
) -> float:
    """Call ``step()`` (a session's tick, and what the test records of it) while the bridge
    ``process`` streams, until ``enough()`` holds; then end the bridge as Ctrl-C or a
    service manager would (SIGTERM) and wait for it. Returns the seconds it streamed.

    Fails the test, naming ``what`` was awaited and with the bridge's stderr, when the
    bridge ends first, when ``seconds`` pass, or when it exits non-zero; kills it if
    ``step`` or ``enough`` raise.

    Why not a stream of fixed seconds: on a loaded machine (CI, two cores, other suites
    beside) the ticks come seldom and the session's first solves are slow, so a fixed
    stream shows fewer poses than a quiet one, and a count asserted after it failed by
    chance. Streaming until the test has seen enough makes the count the product's
    property; only its waiting depends on the machine."""
    start = time.monotonic()
    try:
        while not enough():
            if process.poll() is not None:
                _out, err = process.communicate(timeout=60)
                pytest.fail(
                    f"the bridge ended (exit {process.returncode}) after "
                    f"{time.monotonic() - start:.1f} s, before {what}: {err}"
                )
            if time.monotonic() - start > seconds:
                pytest.fail(f"gave up after {seconds:.0f} s of stream waiting for {what}")
            step()
    except BaseException:
        if process.poll() is None:
            process.kill()
            process.communicate(timeout=60)
        raise
    streamed = time.monotonic() - start
    process.terminate()
    _out, err = process.communicate(timeout=60)
    ended = process.returncode
    assert ended == 0, f"the bridge, ended after {what}: exit {ended}, {err}"
    return streamed
