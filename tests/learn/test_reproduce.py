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
