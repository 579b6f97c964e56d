"""The plugin system: hooks documented and exercised, entry points, the example plugin."""

import inspect
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from mazex.core import hookspecs
from mazex.core.plugins import KINDS, build_registry, get_plugin_manager

ROOT = Path(__file__).resolve().parents[1]
HOOKS = [name for name, fn in inspect.getmembers(hookspecs, inspect.isfunction)
         if name.startswith("register_")]


def test_every_hook_is_documented():
    assert HOOKS
    for name in HOOKS:
        doc = inspect.getdoc(getattr(hookspecs, name))
        assert doc and ":param register:" in doc and ":returns:" in doc, name


def test_every_hook_has_an_implementation_and_a_kind():
    pm = get_plugin_manager()
    hook_names = {hook for _, hook in KINDS.values()}
    assert hook_names == set(HOOKS)
    for name in HOOKS:
        assert getattr(pm.hook, name).get_hookimpls(), f"no plugin implements {name}"


def test_builtins_come_from_entry_points_like_third_parties(registry):
    pm = get_plugin_manager()
    dists = {d.metadata["name"] for _, d in pm.list_plugin_distinfo()}
    assert {"mazex-nf", "mazex-voronoi", "mazex-no-partition", "mazex-broadcast"} <= dists
    assert registry.get("selector", "nearest-frontier").name == "nf"


def test_registry_without_entry_points_is_empty():
    reg = build_registry(get_plugin_manager(load_entrypoints=False))
    assert all(not reg.names(k) for k in KINDS)


def test_parameters_are_validated(registry):
    from mazex.core import ExploreError

    with pytest.raises(ExploreError, match="range"):
        registry.create("comm", "broadcast", {"range": "-1"})
    with pytest.raises(ExploreError, match="int"):
        registry.create("comm", "broadcast", {"range": "abc"})
    with pytest.raises(ExploreError, match="no parameter"):
        registry.create("comm", "broadcast", {"rnage": "2"})


@pytest.mark.slow
def test_example_plugin_installs_and_runs_through_explore(tmp_path):
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-index",
                    "--no-build-isolation", "--target", str(target),
                    str(ROOT / "examples" / "farthest-frontier")], check=True, timeout=300)
    env = dict(os.environ, PYTHONPATH=str(target))
    exe = Path(sys.executable).with_name("explore")
    listed = subprocess.run([str(exe), "plugins"], env=env, capture_output=True, text=True, timeout=300)
    assert "farthest" in listed.stdout and "mazex-farthest-frontier" in listed.stdout
    out = subprocess.run([str(exe), "run", "--selector", "farthest", "--size", "15", "--agents", "3",
                          "--param", "max_distance=40", "--json"],
                         env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    row = json.loads(out.stdout)
    assert row["selector"] == "farthest" and row["params"] == {"max_distance": 40}
    assert row["completed"] and row["map_quality"] == 1.0
    nf = subprocess.run([str(exe), "run", "--selector", "nf", "--size", "15", "--agents", "3", "--json"],
                        env=env, capture_output=True, text=True, timeout=300)
    assert json.loads(nf.stdout)["exploration_cost"] != row["exploration_cost"]
    bad = subprocess.run([str(exe), "run", "--selector", "farthest", "--param", "max_distance=-2"],
                         env=env, capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "max_distance" in bad.stderr
