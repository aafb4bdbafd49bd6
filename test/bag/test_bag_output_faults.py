# SPDX-License-Identifier: Apache-2.0
"""`lbcs bag` never writes over its own input, and `recover` of nothing leaves nothing
(issue 21, item 12)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from lbcs_ros.bag import BagError, recover
from lbcs_ros.cli.main import main

pytestmark = pytest.mark.ros_free

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "bags" / "example_9_2"  # the shortest of the lockstep sample bags


def lbcs(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    capsys.readouterr()
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_line(err: str) -> str:
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err.rstrip("\n")


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_bag_export_never_writes_over_the_bag(capsys: pytest.CaptureFixture[str],
                                              tmp_path: Path) -> None:
    """Before: `-o BAG/x.mcap` replaced the bag with the CSV (`-o BAG/metadata.yaml` its
    metadata), and said it succeeded."""
    bag = tmp_path / "bag"
    shutil.copytree(SHIPPED, bag)
    before = snapshot(bag)
    (mcap,) = bag.glob("*.mcap")
    link = tmp_path / "link.mcap"
    link.symlink_to(mcap)
    cases = [(str(bag), mcap), (str(bag), bag / "metadata.yaml"), (str(bag), link),
             (str(mcap), mcap), (str(bag), bag), (str(bag), bag / "." / mcap.name)]
    for source, out in cases:
        code, stdout, err = lbcs(capsys, "bag", "export", source, "-o", str(out))
        assert code == 2 and stdout == "", (source, out)
        line = one_line(err)
        assert line.startswith(f"lbcs bag: -o {out}: is "), line
        assert line.endswith(", an input of the export; name another file"), line
    assert snapshot(bag) == before


def test_bag_export_may_not_overwrite_the_scenario_it_was_given(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    scenario = tmp_path / "s.yaml"
    shutil.copy(ROOT / "config" / "scenarios" / "example_9_2.yaml", scenario)
    before = scenario.read_bytes()
    code, _, err = lbcs(capsys, "bag", "export", str(SHIPPED), "--scenario", str(scenario),
                        "-o", str(scenario))
    assert code == 2 and "an input of the export" in one_line(err)
    assert scenario.read_bytes() == before


def test_bag_export_writes_a_csv_beside_the_bag(capsys: pytest.CaptureFixture[str],
                                                tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    shutil.copytree(SHIPPED, bag)
    code, out, err = lbcs(capsys, "bag", "export", str(bag), "-o", str(bag / "run.csv"))
    assert code == 0 and out.startswith(f"{bag / 'run.csv'}: "), err
    assert (bag / "run.csv").read_text().startswith("# lbcs_ros world: ")
    assert sorted(p.name for p in bag.iterdir() if p.name.startswith(".")) == []


def test_recover_with_nothing_readable_leaves_no_empty_bag(capsys: pytest.CaptureFixture[str],
                                                           tmp_path: Path) -> None:
    """Before: an empty bag was written (and blocked the retry with another source)."""
    (mcap,) = SHIPPED.glob("*.mcap")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(mcap.read_bytes()[:8])  # the magic alone
    out = tmp_path / "rec"
    code, stdout, err = lbcs(capsys, "bag", "recover", str(cut), "-o", str(out))
    assert code == 2 and stdout == ""
    assert one_line(err).startswith(f"lbcs bag: {cut}: nothing readable")
    assert err.rstrip().endswith("; no bag written")
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["cut.mcap"]
    with pytest.raises(BagError, match="nothing readable"):
        recover(cut, tmp_path / "rec.mcap")
    assert not (tmp_path / "rec.mcap").exists()
