"""SPEC §6: every row of the paper's Tables 1 and 2, through the API and the CLI."""

import subprocess
import sys

import pytest

import toposlice
from conftest import TABLE_ROWS
from toposlice.cli import main
from toposlice.topology.paper import TABLES


def test_all_39_rows_of_the_published_tables():
    rows = [r for t in TABLES.values() for r in t]
    assert len(rows) == 39
    for ident, upper, lower, s, paper, _ in rows:
        assert toposlice.count_candidates(lower, upper, singularities=s) == paper, (ident, upper, lower)


@pytest.mark.parametrize("upper,lower,s,expected", TABLE_ROWS)
def test_row_api(upper, lower, s, expected):
    assert toposlice.count_candidates(lower, upper, singularities=s) == expected
    # symmetric in the two slices
    assert toposlice.count_candidates(upper, lower, singularities=s) == expected
    # as parent lists too
    assert toposlice.count_candidates([-1] * lower, [-1] * upper, singularities=s) == expected
    assert s in toposlice.candidate_census(lower, upper)


@pytest.mark.parametrize("upper,lower,s,expected", TABLE_ROWS)
def test_row_cli(upper, lower, s, expected, capsys):
    assert main(["count", "--lower", str(lower), "--upper", str(upper), "--singularities", str(s)]) == 0
    assert capsys.readouterr().out.strip() == str(expected)


def test_minimum_rows_default_to_minimum():
    for upper, lower, s, expected in TABLE_ROWS:
        if s == abs(upper - lower):
            assert toposlice.count_candidates(lower, upper) == expected


def test_console_script_prints_670320():
    out = subprocess.run([sys.executable, "-m", "toposlice", "count", "--lower", "6", "--upper", "7",
                          "--singularities", "3"], capture_output=True, text=True, check=True)
    assert out.stdout == "670320\n"


def test_tables_command_reports_all_rows(capsys):
    assert main(["tables"]) == 0
    out = capsys.readouterr().out
    assert "39 of 39 rows reproduced exactly" in out
    assert "DIFFERENT" not in out
