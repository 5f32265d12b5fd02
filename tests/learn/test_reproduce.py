"""`uavcover reproduce --quick` trains, evaluates and reports, and resumes finished rows."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from uavcover.cli import app
from uavcover.learn.reproduce import rows

runner = CliRunner()


def test_every_paper_number_has_a_row() -> None:
    papers = {(r.table, r.paper) for r in rows() if r.paper is not None}
    for value in (
        40.86,
        18.43,
        19.80,
        15.91,
        60.95,
        31.85,
        16.20,
        147.30,
        24.50,
        41.81,
        17.06,
        19.40,
        19.08,
        18.73,
        20.01,
        28.19,
        36.42,
        62.32,
        132.25,
        235.74,
        32.72,
        27.58,
        24.28,
        22.79,
        30.44,
        50.76,
        82.85,
    ):
        assert any(v == value for _, v in papers), value


def test_quick_reproduce_of_tables_1_and_4_and_resume(tmp_path) -> None:
    work = tmp_path / "work"
    args = [
        "reproduce",
        "--quick",
        "--table",
        "1",
        "--table",
        "4",
        "--episodes",
        "32",
        "--trials",
        "4",
        "--work",
        str(work),
        "--report",
        str(tmp_path / "r.md"),
    ]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    text = (tmp_path / "r.md").read_text()
    assert "Table 1" in text and "Table 4" in text and "40.86" in text and "wind 40 %" in text
    assert "EMAC / NRL" in text
    finished = sorted(p.name for p in (work / "rows").iterdir())
    assert len(finished) == 7 + 13
    row = json.loads((work / "rows" / "t1-iql.json").read_text())
    assert row["paper"] == 40.86 and row["trials"] == 4 and row["train_s"] > 0
    policies = {p.name for p in (work / "policies").glob("*.pt")}
    assert policies == {
        "t1-emac.pt",
        "t1-emac-paper.pt",
        "t1-iac.pt",
        "t1-iac-ppo.pt",
        "t1-iql.pt",
    }
    # resuming touches nothing: rows and policies are reused
    stamp = (work / "rows" / "t1-iql.json").stat().st_mtime_ns
    again = runner.invoke(app, args)
    assert again.exit_code == 0
    assert (work / "rows" / "t1-iql.json").stat().st_mtime_ns == stamp
    assert "table 1:" not in again.output  # no row was recomputed


def test_reproduce_rejects_a_bad_table(tmp_path) -> None:
    result = runner.invoke(app, ["reproduce", "--table", "7", "--work", str(tmp_path)])
    assert result.exit_code == 2


def _row(label: str, mean: float, completed: float, paper: float | None = None) -> dict:
    return {
        "table": 1, "label": label, "paper": paper, "completion_time_mean": mean,
        "completion_time_std": 1.0, "coverage_mean": 1.0, "completed_fraction": completed,
        "ratio_to_lb_mean": 2.0, "train_s": None,
    }  # fmt: skip


def _table1(emac_paper: tuple[float, float], frontier: float) -> list[dict]:
    return [
        _row("IQL", 40.0, 0.9),
        _row("IAC (paper algorithm)", 95.0, 0.06),
        _row("IAC (iac-ppo)", 28.0, 1.0),
        _row("NRL", 23.0, 1.0),
        _row("EMAC (paper algorithm)", *emac_paper),
        _row("EMAC (shipped variant)", 18.0, 1.0),
        _row("frontier (not in the paper)", frontier, 1.0),
    ]


def test_table1_conclusions_follow_the_numbers() -> None:
    """The notes are computed: numbers on the other side flip each conclusion."""
    from uavcover.learn.reproduce import Budget, report

    slow = report(_table1((98.0, 0.02), frontier=13.0), Budget.quick(), "abc", "emac-ppo")
    assert "neither learns within this budget" in slow
    assert "EMAC / frontier = 1.38 (frontier finishes sooner)" in slow
    assert "ordering EMAC < IAC < IQL holds" in slow
    flipped = report(_table1((20.0, 0.95), frontier=25.0), Budget.quick(), "abc", "emac-ppo")
    assert "only EMAC learns within this budget" in flipped and "neither" not in flipped
    assert "EMAC / frontier = 0.72 (EMAC finishes sooner)" in flipped
    assert "frontier finishes sooner" not in flipped
