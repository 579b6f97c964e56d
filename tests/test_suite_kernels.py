"""The kernels compiled before the suite's workers start (tests/suite_kernels.py)."""

import suite_kernels


def test_the_two_groups_hold_every_shared_combination_once_with_about_equal_time():
    first, second = suite_kernels.groups()
    combos = [c[:4] for c in suite_kernels.SHARED]
    assert sorted(first + second) == sorted(combos)
    assert len(set(combos)) == len(combos)
    seconds = {c[:4]: c[-1] for c in suite_kernels.SHARED}
    a, b = sum(seconds[c] for c in first), sum(seconds[c] for c in second)
    # longest first, each to the lighter group: they differ by at most the longest compile
    assert abs(a - b) <= max(seconds.values())


def test_every_shared_combination_names_installed_plugins(registry):
    # a renamed plugin would make a group fail, which only costs the suite its head start
    for selector, comm, partitioner, faults in (c[:4] for c in suite_kernels.SHARED):
        registry.get("selector", selector)
        registry.get("comm", comm)
        registry.get("partitioner", partitioner)
        registry.get("faults", faults)
    for selector in suite_kernels.STEP_BY_STEP:
        registry.get("selector", selector)


def test_the_stamp_changes_with_the_switches(monkeypatch):
    # kernels compiled with other settings are other kernels: their stamp must differ
    before = suite_kernels.source_hash()
    monkeypatch.setenv("MAZEX_ADVANCED_OPT", "1")
    assert suite_kernels.source_hash() != before
