"""Interrupting a sweep (Ctrl-C, SIGTERM) is a failure with a resume hint; a plain script (no
``__main__`` guard) can call ``run_sweep``."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest

EXPLORE = str(Path(sys.executable).with_name("explore"))
SWEEP = ["sweep", "--selector", "nf", "--size", "9", "--agents", "1,2", "--obstacle-prob", "0.85",
         "--reps", "4000", "--chunk", "20"]


def _parts(out: Path) -> list[Path]:
    return sorted(out.glob("part-*.parquet")) if out.is_dir() else []


def _wait_for_parts(proc, out: Path, timeout: float = 120.0) -> None:
    t0 = time.monotonic()
    while len(_parts(out)) < 2:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < timeout, "the sweep wrote nothing"
        time.sleep(0.1)


@pytest.mark.parametrize("sig,code,workers", [(signal.SIGINT, 130, "1"), (signal.SIGTERM, 143, "2")])
def test_a_signal_stops_the_sweep_with_its_exit_code_and_a_resume_hint(tmp_path, sig, code, workers):
    out = tmp_path / "study"
    proc = subprocess.Popen([EXPLORE, *SWEEP, "--workers", workers, "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for_parts(proc, out)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"error: sweep interrupted by {signal.Signals(sig).name}: "), err
    assert "of 8000 runs are done" in last and "run the same command again to resume" in last
    assert "Traceback" not in err
    done = int(last.split(": ")[2].split(" of ")[0])
    df = pd.read_parquet(out)  # every file whole, nothing duplicated
    assert len(df) == done and 0 < done < 8000
    assert not df.duplicated(["agents", "rep"]).any()
    assert not list(out.glob(".tmp-*"))


def test_the_sweeps_own_handlers_are_gone_afterwards(tmp_path):
    from mazex.core.study.plan import SweepSpec
    from mazex.core.study.sweep import run_sweep

    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    run_sweep(SweepSpec(selectors=("nf",), agents=(1,), sizes=(9,), obstacle_probs=(0.85,), reps=2),
              tmp_path / "s", workers=1, progress=False)
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before


SCRIPT = """\
from mazex.core.study import SweepSpec, run_sweep
print("script body ran", flush=True)
spec = SweepSpec(selectors=("nf",), agents=(1, 2), sizes=(9,), obstacle_probs=(0.85,), reps=6)
print(run_sweep(spec, {out!r}, workers=2, chunk=2, progress=False).summary())
"""


def test_a_plain_script_without_a_main_guard_runs_a_local_sweep(tmp_path):
    out = tmp_path / "study"
    script = tmp_path / "plain.py"
    script.write_text(SCRIPT.format(out=str(out)))
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300,
                       cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("script body ran") == 1  # the workers did not rerun the script
    assert "sweep: 12 runs (0 already done, 12 run now, 0 failed)" in r.stdout
    assert len(pd.read_parquet(out)) == 12


def test_a_sweep_started_while_a_worker_bootstraps_names_the_main_guard(tmp_path, monkeypatch):
    import multiprocessing

    from mazex.core import ExploreError
    from mazex.core.study.plan import SweepSpec
    from mazex.core.study.sweep import run_sweep

    monkeypatch.setattr(multiprocessing.current_process(), "_inheriting", True, raising=False)
    with pytest.raises(ExploreError, match='if __name__ == "__main__":'):
        run_sweep(SweepSpec(selectors=("nf",), agents=(1,), sizes=(9,), reps=1), tmp_path / "s")
    assert not (tmp_path / "s").exists()  # refused before anything was created
