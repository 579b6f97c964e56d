"""What plugins return is checked (issue 13, item 6): wrong shapes, dtypes or values from any
plugin kind end the run with a PluginError naming the plugin and the problem (exit code 1 on the
command line), never a silent truncation, broadcast or a run that ends early."""

import numpy as np
import pytest
from typer.testing import CliRunner

from mazex.cli.app import app
from mazex.core import ExperimentConfig, ModelOptions, PluginError, run_batch
from mazex.core.plugins import Entry


def plugin(registry, kind, base_name, name, **methods):
    """A subclass of the built-in ``base_name`` with ``methods`` replaced, registered as ``name``."""
    base = registry.get(kind, base_name).cls
    cls = type(name.title().replace("-", ""), (base,), {"name": name, "aliases": (), **methods})
    registry.entries[kind][name] = Entry(kind, name, cls, "test", "0")
    return name


@pytest.fixture
def bad(registry):
    added = []

    def make(kind, base_name, name, **methods):
        added.append((kind, name))
        return plugin(registry, kind, base_name, name, **methods)

    yield make
    for kind, name in added:
        del registry.entries[kind][name]


def run(registry, selector="nf", partitioner="voronoi", comm="broadcast", agents=3, fused=True):
    cfg = ExperimentConfig(selector=selector, partitioner=partitioner, comm=comm, agents=agents, size=11,
                           options=ModelOptions(fused=fused))
    return run_batch(cfg, [0, 1], registry=registry)


def nf_select(fn):
    """A ``select`` that takes nf's answer and changes it with ``fn(goals, ctx)``."""
    def select(self, ctx):
        return fn(type(self).__mro__[1].select(self, ctx), ctx)
    return select


SELECT_CASES = {
    "on a known wall": (lambda g, ctx: np.zeros_like(g), "returned a goal on a known wall (0, 0)"),
    "floats": (lambda g, ctx: g + 0.5, "returned goals of dtype float64, expected integers"),
    "whole floats": (lambda g, ctx: g.astype(float), "returned goals of dtype float64, expected integers"),
    "NaN": (lambda g, ctx: np.full(g.shape, np.nan), "dtype float64 (NaN included)"),
    "wrong shape": (lambda g, ctx: g[:, :1], "returned goals of shape"),
    "one goal for all": (lambda g, ctx: g[0], "returned goals of shape (2,)"),
    "outside": (lambda g, ctx: g + 100, "outside the 11x11 grid"),
    "None": (lambda g, ctx: None, "select returned None"),
    "booleans": (lambda g, ctx: g > 0, "returned goals of dtype bool"),
}


@pytest.mark.parametrize("case", sorted(SELECT_CASES))
def test_bad_goals_are_plugin_errors(registry, bad, case):
    change, needle = SELECT_CASES[case]
    name = bad("selector", "nf", f"bad-{case.replace(' ', '-').lower()}", select=nf_select(change))
    with pytest.raises(PluginError, match="selector 'bad-") as err:
        run(registry, selector=name)
    assert needle in str(err.value)


def hedac_next(fn):
    def next_cells(self, ctx):
        return fn(type(self).__mro__[1].next_cells(self, ctx), ctx)
    return next_cells


@pytest.mark.parametrize("change,needle", [
    (lambda n, ctx: n + 0.0, "next_cells returned next cells of dtype float64, expected integers"),
    (lambda n, ctx: n + 2, "moved an agent by more than one cell"),
    (lambda n, ctx: n[:, :1], "returned next cells of shape (1, 1), expected (1, 2)"),
    (lambda n, ctx: np.full_like(n, -1), "outside the 11x11 grid"),
])
def test_bad_next_cells_are_plugin_errors(registry, bad, change, needle):
    name = bad("selector", "hedac", "bad-move", next_cells=hedac_next(change))
    with pytest.raises(PluginError, match="selector 'bad-move'") as err:
        run(registry, selector=name)
    assert needle in str(err.value)


def broadcast_exchange(fn):
    def exchange(self, known, pos, active):
        return fn(type(self).__mro__[1].exchange(self, known, pos, active))
    return exchange


@pytest.mark.parametrize("change,needle", [
    (lambda b: int(b.sum()), "returned bits of shape (), expected (1,)"),
    (lambda b: b[:0], "returned bits of shape (0,), expected (1,)"),
    (lambda b: b * 1.0, "returned bits of dtype float64"),
    (lambda b: -b - 1, "returned negative bits"),
    (lambda b: None, "exchange returned None"),
])
def test_bad_bits_are_plugin_errors(registry, bad, change, needle):
    name = bad("comm", "broadcast", "bad-bits", exchange=broadcast_exchange(change))
    with pytest.raises(PluginError, match="comm 'bad-bits' exchange") as err:
        run(registry, comm=name)
    assert needle in str(err.value)


def broadcast_range(fn):
    def in_range(self, pos):
        return fn(type(self).__mro__[1].in_range(self, pos))
    return in_range


@pytest.mark.parametrize("change,needle", [
    (lambda m: m[:, :, 0], "returned a range matrix of shape (1, 3), expected (1, 3, 3)"),
    (lambda m: m * 0.5, "returned a range matrix of dtype float64, expected bool"),
    (lambda m: m & ~np.eye(m.shape[1], dtype=bool), "diagonal is not all True"),
])
def test_bad_range_matrices_are_plugin_errors(registry, bad, change, needle):
    name = bad("comm", "broadcast", "bad-range", in_range=broadcast_range(change))
    with pytest.raises(PluginError, match="comm 'bad-range' in_range") as err:
        run(registry, comm=name)
    assert needle in str(err.value)


@pytest.mark.parametrize("methods,needle", [
    ({"initial": lambda self, interior, starts: np.zeros(interior.shape, dtype=np.int16)},
     "initial returned owners of shape (11, 11), expected (1, 11, 11)"),
    ({"initial": lambda self, interior, starts: np.full((len(starts), *interior.shape), 7)},
     "initial returned owners in [7, 7], expected -1 (none) to 2"),
    ({"initial": lambda self, interior, starts: np.zeros((len(starts), *interior.shape))},
     "initial returned owners of dtype float64"),
    ({"initial_regions": lambda self, owner, agents: np.ones(owner.shape, dtype=bool)},
     "initial_regions returned regions of shape (1, 11, 11), expected (1, 3, 11, 11)"),
    ({"initial_regions": lambda self, owner, agents: np.full((owner.shape[0], agents, *owner.shape[1:]), 0.5)},
     "initial_regions returned regions of dtype float64, expected bool"),
    ({"merge": lambda self, region, in_range, active: region},
     "merge returned ndarray; it must update the regions in place and return None"),
])
def test_bad_regions_are_plugin_errors(registry, bad, methods, needle):
    name = bad("partitioner", "voronoi", "bad-regions", **methods)
    with pytest.raises(PluginError, match="partitioner 'bad-regions'") as err:
        run(registry, partitioner=name)
    assert needle in str(err.value)


def test_the_command_line_says_it_in_one_line_with_exit_1(registry, bad):
    bad("comm", "broadcast", "scalar-bits", exchange=broadcast_exchange(lambda b: int(b.sum())))
    r = CliRunner().invoke(app, ["run", "--comm", "scalar-bits", "--selector", "nf", "--size", "11"])
    assert r.exit_code == 1, r.output
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.output
    assert r.stderr.startswith("error: comm 'scalar-bits' exchange returned bits of shape (), expected (1,)")
