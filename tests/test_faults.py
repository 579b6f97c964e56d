"""Faults (issue 13, items 2 and 3): a plugin that hangs, a worker killed mid-chunk (local and
Dask), a disk that fills or a directory that cannot be written mid-sweep, a damaged chunk file.
Each sweep ends, keeps every finished run, duplicates none, and resumes to the same dataset."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mazex.core.study import SweepSpec, rep_seed, run_sweep
from mazex.core.study.store import StoreError

from test_study import EXPLORE, KEYS, canonical, env1, explore

# --------------------------------------------------------------------------- a plugin that hangs
SLEEPY = textwrap.dedent('''
    import time

    import numpy as np
    from mazex.core import hookimpl
    from mazex.plugins.nf import NearestFrontier


    def hangs(start):
        """The runs this selector hangs in: agent 0 starts on a cell with (31 r + c) % 3 == 0."""
        return (start[..., 0] * 31 + start[..., 1]) % 3 == 0


    class Sleepy(NearestFrontier):
        name = "sleepy"
        aliases = ()
        summary = "nf that sleeps forever half-way through some runs (a test plugin)"

        def __init__(self, **params):
            super().__init__(**params)
            self.hang = None

        def select(self, ctx):
            if self.hang is None:  # the first call: every agent is on its start
                self.hang = bool(hangs(np.asarray(ctx.pos)[:, 0, :]).any())
            known = (np.asarray(ctx.known) != -1).mean()
            if self.hang and known > 0.5:  # never in the first round (the kernels' loading)
                while True:
                    time.sleep(0.05)
            return super().select(ctx)


    @hookimpl
    def register_goal_selectors(register):
        register(Sleepy)
''')


def plugin_site(tmp_path, name, source):
    site = tmp_path / "site"
    info = site / f"mazex_{name}-0.1.dist-info"
    info.mkdir(parents=True)
    (site / f"mazex_{name}.py").write_text(source)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: mazex-{name}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[mazex]\n{name} = mazex_{name}\n")
    return site


def hanging_reps(size, p, agents, reps):
    from mazex.core import make_run

    ns = {}
    exec(SLEEPY, ns)
    return {r for r in range(reps)
            if ns["hangs"](make_run(rep_seed(0, size, p, agents, r), size, p, agents)[1][0])}


HANG_SWEEP = ["--selector", "nf,sleepy", "--agents", "2", "--size", "15", "--obstacle-prob", "0.85",
              "--reps", "6", "--chunk", "3", "--run-timeout", "2"]


def check_hang_dataset(out, r, limit="2"):
    hung = hanging_reps(15, 0.85, 2, 6)
    assert 0 < len(hung) < 6
    assert r.returncode == 1, r.stderr
    errors = [line for line in r.stderr.splitlines() if line.startswith("error:")]
    assert errors == [f"error: {len(hung)} of 12 runs failed (recorded with completed=false and "
                      f"their error in {out})"], r.stderr
    df = pd.read_parquet(out)
    assert len(df) == 12 and not df.duplicated(KEYS).any()
    bad = df[df["error"].notna()]
    assert set(bad["selector"]) == {"sleepy"} and set(bad["rep"]) == hung
    assert (bad["error"] == f"timed out after {limit} s").all() and (~bad["completed"]).all()
    good = df[df["error"].isna()]
    assert good["completed"].all() and len(good) == 12 - len(hung)
    # the healthy runs of sleepy's chunks are nf's runs exactly (sleepy is nf until it sleeps)
    ok = good[good["selector"] == "sleepy"].set_index("rep")["rounds"]
    nf = df[df["selector"] == "nf"].set_index("rep")["rounds"]
    assert (ok == nf.loc[ok.index]).all()


def test_a_hanging_plugin_times_out_and_the_sweep_goes_on(tmp_path):
    site = plugin_site(tmp_path, "sleepy", SLEEPY)
    out = tmp_path / "hang"
    t0 = time.monotonic()
    r = explore("sweep", *HANG_SWEEP, "--workers", "2", "--out", str(out), env=env1(PYTHONPATH=str(site)),
                timeout=170)
    check_hang_dataset(out, r)
    assert time.monotonic() - t0 < 150


def test_a_hanging_plugin_times_out_on_dask(tmp_path, monkeypatch):
    distributed = pytest.importorskip("distributed")
    site = plugin_site(tmp_path, "sleepy", SLEEPY)
    monkeypatch.syspath_prepend(str(site))  # spawned worker processes take this process's path
    monkeypatch.setenv("PYTHONPATH", str(site))
    out = tmp_path / "hang-dask"
    # worker processes (tasks in a worker thread: the limit is an asynchronous exception there)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None,
                                  env={"MAZEX_THREADS": "1"}) as cluster:
        r = explore("sweep", *HANG_SWEEP, "--executor", "dask", "--scheduler", cluster.scheduler_address,
                    "--out", str(out), env=env1(PYTHONPATH=str(site)), timeout=170)
    check_hang_dataset(out, r)


# --------------------------------------------------------------------------- killed workers
def children(pid):
    """Process ids whose parent is ``pid``."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(entry.name))
    return out


KILL_SWEEP = ["sweep", "--selector", "nf,cu-lvp", "--agents", "1,2,4", "--size", "15",
              "--obstacle-prob", "0.85,0.15", "--reps", "8", "--chunk", "2"]


def parts(out):
    return [p for p in out.iterdir() if p.name.startswith("part-")] if out.is_dir() else []


def test_a_local_worker_killed_mid_sweep_is_replaced_and_nothing_is_lost(tmp_path):
    out = tmp_path / "killed"
    proc = subprocess.Popen([EXPLORE, *KILL_SWEEP, "--workers", "2",
                             "--out", str(out)], env=env1(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not parts(out):  # the workers are computing
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
            time.sleep(0.02)
        workers = [c for c in children(proc.pid)
                   if "spawn_main" in Path(f"/proc/{c}/cmdline").read_text()]
        assert workers, "no worker process found"
        os.kill(workers[0], signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=240)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr
    assert "96 runs (0 already done, 96 run now, 0 failed)" in stdout
    df = pd.read_parquet(out)
    assert len(df) == 96 and not df.duplicated(KEYS).any() and df["error"].isna().all()
    whole = tmp_path / "whole"
    assert explore(*KILL_SWEEP, "--workers", "1", "--out", str(whole)).returncode == 0
    pd.testing.assert_frame_equal(canonical(df), canonical(pd.read_parquet(whole)))


def test_a_dask_worker_killed_mid_sweep_still_gives_every_row(tmp_path):
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "dask-killed"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None,
                                  env={"MAZEX_THREADS": "1"}) as cluster:
        with distributed.Client(cluster) as client:
            pids = client.run(os.getpid)
        proc = subprocess.Popen([EXPLORE, *KILL_SWEEP, "--executor", "dask",
                                 "--scheduler", cluster.scheduler_address, "--out", str(out)], env=env1(),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            deadline = time.monotonic() + 150
            while not parts(out):
                assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
                time.sleep(0.02)
            os.kill(next(iter(pids.values())), signal.SIGKILL)
            stdout, stderr = proc.communicate(timeout=300)
        finally:
            if proc.poll() is None:
                proc.kill()
    assert proc.returncode == 0, stderr
    df = pd.read_parquet(out)
    assert len(df) == 96 and not df.duplicated(KEYS).any() and df["error"].isna().all()


# --------------------------------------------------------------------------- the disk
SMALL_SPEC = SweepSpec(selectors=("nf",), agents=(1, 2), sizes=(9,), obstacle_probs=(0.85,), reps=4)


def test_a_full_disk_mid_sweep_is_one_error_and_resume_works(tmp_path, monkeypatch):
    from mazex.core.study import store

    real, calls = store.pq.write_table, []

    def fills_up(table, where, **kw):
        calls.append(where)
        if len(calls) > 3:
            Path(where).write_bytes(b"PAR1 half a file")  # what a full disk leaves
            raise OSError(28, "No space left on device")
        return real(table, where, **kw)

    monkeypatch.setattr(store.pq, "write_table", fills_up)
    out = tmp_path / "full"
    with pytest.raises(StoreError, match=r"cannot write part-nf-\w+-\d+-\d+\.parquet in .*: No space left "
                                         r"on device; the 3 finished chunk files are kept"):
        run_sweep(SMALL_SPEC, out, workers=1, chunk=1)
    assert len(parts(out)) == 3 and not [p for p in out.iterdir() if p.name.startswith(".tmp-")]
    assert len(pd.read_parquet(out)) == 3
    monkeypatch.setattr(store.pq, "write_table", real)  # space is back
    result = run_sweep(SMALL_SPEC, out, workers=1, chunk=1)
    assert (result.skipped, result.ran, result.failed) == (3, 5, 0)
    whole = run_sweep(SMALL_SPEC, tmp_path / "whole", workers=1)
    pd.testing.assert_frame_equal(canonical(pd.read_parquet(out)), canonical(pd.read_parquet(whole.out)))


def test_the_command_line_says_so_in_one_line_with_exit_1(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from mazex.cli.app import app
    from mazex.core.study import store

    def full(*a, **kw):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(store.pq, "write_table", full)
    r = CliRunner().invoke(app, ["sweep", "--selector", "nf", "--agents", "1", "--size", "9", "--reps", "2",
                                 "--obstacle-prob", "0.85", "--workers", "1", "--out", str(tmp_path / "o")])
    assert r.exit_code == 1 and "Traceback" not in r.output
    # besides the plain progress lines (stderr is not a terminal), one error line
    errors = [line for line in r.stderr.splitlines() if not line.startswith("sweep: ")]
    assert len(errors) == 1 and "No space left on device" in errors[0]


def test_an_unwritable_directory_is_one_line_exit_2(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from mazex.cli.app import app
    from mazex.core.study import store

    def denied(*a, **kw):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(store.os, "open", denied)
    r = CliRunner().invoke(app, ["sweep", "--selector", "nf", "--agents", "1", "--size", "9", "--reps", "2",
                                 "--workers", "1", "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "Traceback" not in r.output, r.output
    assert r.stderr == f"error: cannot write to {tmp_path / 'o'}: Permission denied\n"


# --------------------------------------------------------------------------- damaged chunk files
@pytest.mark.parametrize("damage", ["truncate", "flip bytes", "wrong reps"])
def test_a_damaged_chunk_file_is_set_aside_and_run_again(tmp_path, damage, capsys):
    import pyarrow.parquet as pq

    out = tmp_path / "d"
    run_sweep(SMALL_SPEC, out, workers=1, chunk=2)
    victim = sorted(parts(out))[1]
    data = victim.read_bytes()
    if damage == "truncate":
        victim.write_bytes(data[: len(data) // 2])
    elif damage == "flip bytes":
        mid = len(data) // 2
        victim.write_bytes(data[:mid] + bytes(b ^ 0xFF for b in data[mid:mid + 64]) + data[mid + 64:])
    else:
        table = pq.read_table(victim)
        pq.write_table(table.slice(0, 1), victim)
    capsys.readouterr()
    result = run_sweep(SMALL_SPEC, out, workers=1, chunk=2)
    err = capsys.readouterr().err
    assert f"warning: {victim} is " in err and "its runs will be run again" in err
    assert (result.skipped, result.ran) == (6, 2)
    assert (out / f".damaged-{victim.name}").exists()
    whole = run_sweep(SMALL_SPEC, tmp_path / "whole", workers=1)
    pd.testing.assert_frame_equal(canonical(pd.read_parquet(out)), canonical(pd.read_parquet(whole.out)))


def test_explore_run_has_a_time_limit_too(registry):
    from typer.testing import CliRunner

    from mazex.cli.app import app
    from mazex.core.plugins import Entry

    nf = registry.get("selector", "nf").cls

    class Stuck(nf):
        name = "stuck"
        aliases = ()

        def select(self, ctx):
            if (np.asarray(ctx.known) != -1).mean() > 0.5:  # under way: sleeps forever
                time.sleep(3600)
            return super().select(ctx)

    registry.entries["selector"]["stuck"] = Entry("selector", "stuck", Stuck, "test", "0")
    try:
        t0 = time.monotonic()
        r = CliRunner().invoke(app, ["run", "--selector", "stuck", "--size", "15", "--agents", "2",
                                     "--run-timeout", "1.5"])
        assert time.monotonic() - t0 < 60
    finally:
        del registry.entries["selector"]["stuck"]
    errors = [line for line in r.stderr.splitlines() if not line.startswith("[Taichi]")]
    assert r.exit_code == 1 and errors == ["error: the run timed out after 1.5 s (--run-timeout)"], r.output


KILLER = SLEEPY.replace("time.sleep(0.05)", "os.kill(os.getpid(), signal.SIGKILL)").replace(
    "import time", "import os\nimport signal\nimport time").replace('"sleepy"', '"killer"').replace(
    "class Sleepy", "class Killer").replace("register(Sleepy)", "register(Killer)")


def test_a_run_that_kills_its_worker_is_found_and_recorded(tmp_path):
    """A plugin that crashes its process (SIGKILL) half-way through some runs: the pool is
    restarted, the chunks re-run, the guilty runs found by running them alone and recorded as
    failed; every other run is kept."""
    site = plugin_site(tmp_path, "killer", KILLER)
    out = tmp_path / "killer"
    r = explore("sweep", "--selector", "nf,killer", "--agents", "2", "--size", "15", "--obstacle-prob", "0.85",
                "--reps", "6", "--chunk", "3", "--workers", "2", "--out", str(out),
                env=env1(PYTHONPATH=str(site)), timeout=170)
    hung = hanging_reps(15, 0.85, 2, 6)
    assert r.returncode == 1, r.stderr
    df = pd.read_parquet(out)
    assert len(df) == 12 and not df.duplicated(KEYS).any()
    bad = df[df["error"].notna()]
    assert set(bad["selector"]) == {"killer"} and set(bad["rep"]) == hung
    assert (bad["error"] == "worker process died running it (alone)").all()
    assert df[df["error"].isna()]["completed"].all()
