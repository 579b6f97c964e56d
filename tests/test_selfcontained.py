"""The repository is self-contained: the calibration figures ship with mazex-core and nothing in
the code, tests or docs points outside the repository."""

import csv
import re
import sys
from importlib import resources
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import calibrate  # noqa: E402


def test_calibration_figures_are_package_data():
    path = resources.files("mazex.core") / "data" / "reference-15.csv"
    rows = list(csv.DictReader(path.open()))
    assert len(rows) == 72 and {r["selector"] for r in rows} == {"nf", "cu-mnm", "cu-jgr", "cu-bso",
                                                                "hedac", "cu-lvp"}
    assert Path(str(calibrate.DEFAULT_CSV)).resolve().is_relative_to(ROOT)


def test_a_missing_calibration_file_is_one_line(tmp_path, capsys):
    assert calibrate.main(["--csv", str(tmp_path / "nope.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: calibration figures ")


def test_nothing_points_outside_the_repository():
    outside = re.compile(r"\.\./" + "shared" + r"|/work/" + "shared")
    for path in ROOT.rglob("*"):
        if (path.suffix in {".py", ".md", ".toml", ".cfg"} or path.name == "Makefile") and \
                not any(part.startswith(".") for part in path.relative_to(ROOT).parts):
            assert not outside.search(path.read_text()), path
