"""Optional dependencies: without dask, distributed and matplotlib (a plugin author's minimal
install) ``explore run`` works, and the commands that need one name the extra to install."""

import subprocess
import sys
import textwrap

import pytest

BLOCK = textwrap.dedent("""
    import sys
    from importlib.abc import MetaPathFinder

    class Missing(MetaPathFinder):  # as if dask, distributed and matplotlib were not installed
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in ("dask", "distributed", "matplotlib"):
                raise ModuleNotFoundError(f"No module named {name!r}", name=name)
            return None

    sys.meta_path.insert(0, Missing())
    sys.argv = ["explore"] + sys.argv[1:]
    from mazex.cli.app import main
    main()
""")


def explore_without_extras(*args, cwd=None):
    return subprocess.run([sys.executable, "-c", BLOCK, *args], capture_output=True, text=True,
                          timeout=300, cwd=cwd)


def test_run_needs_no_extra():
    r = explore_without_extras("run", "--selector", "nf", "--size", "9", "--json")
    assert r.returncode == 0, r.stderr
    assert '"rounds"' in r.stdout


@pytest.mark.parametrize("args,needs,extra", [
    (["report", "DATASET", "--out", "REPORT"], "explore report needs matplotlib", "plots"),
    (["tune", "--param", "lambda=0,1", "--out", "TUNE"], "explore tune needs matplotlib", "plots"),
    (["sweep", "--executor", "dask", "--scheduler", "tcp://127.0.0.1:1", "--out", "SWEEP"],
     "--executor dask needs dask", "dask"),
])
def test_commands_that_need_an_extra_name_it(tmp_path, args, needs, extra):
    args = [str(tmp_path / a) if a.isupper() else a for a in args]
    r = explore_without_extras(*args)
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip().splitlines() == [
        f"error: {needs}, which is not installed: pip install 'mazex-core[{extra}]' "
        "(or 'mazex-core[study]')"]
    assert not (tmp_path / "SWEEP").exists() and not (tmp_path / "TUNE").exists()
