"""The command line: help lists the commands, benchmarks print JSON, bad input exits 2."""

from __future__ import annotations

import json
import subprocess
import sys

from typer.testing import CliRunner

from uavcover.cli import app

runner = CliRunner()


def test_help_lists_commands() -> None:
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    assert "bench" in result.output


def test_bench_env_json_fields() -> None:
    result = runner.invoke(app, ["bench", "env", "--envs", "8", "--steps", "20", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    for key in ("agent_steps_per_s", "envs", "agents", "size"):
        assert key in data
    assert data["envs"] == 8 and data["agent_steps_per_s"] > 0


def test_bad_input_is_one_line_and_exit_code_2() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "uavcover.cli", "bench", "env", "--sensor", "8", "--steps", "2"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "sensors[0]" in lines[0] and "odd" in lines[0]
