"""The command line: output, JSON, exit codes, one clear line on errors."""

import json
import subprocess
import sys

import pytest

from toposlice.cli import main


def run(*args):
    return subprocess.run([sys.executable, "-m", "toposlice", *args], capture_output=True, text=True)


def test_count_with_parent_list(capsys):
    assert main(["count", "--lower=-1,-1,-1,2", "--upper", "3"]) == 0
    assert capsys.readouterr().out.strip() == "12"
    # the '=' can be left out
    assert main(["count", "--lower", "-1,-1,-1,2", "--upper", "3"]) == 0
    assert capsys.readouterr().out.strip() == "12"


def test_count_json_census(capsys):
    assert main(["count", "--lower", "6", "--upper", "7", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["minimum_singularities"] == 1
    assert out["census"]["3"] == 670320
    assert out["census"]["13"] == 1
    assert main(["count", "--lower", "6", "--upper", "7", "--json", "-s", "3"]) == 0
    assert json.loads(capsys.readouterr().out)["count"] == 670320


def test_huge_counts_are_strings_in_json(capsys):
    assert main(["count", "--lower", "30", "--upper", "30", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["census"]["0"] == str(265252859812191058636308480000000)


@pytest.mark.parametrize(
    "args, words",
    [
        (["count", "--lower=-1,5", "--upper", "3"], ["contour 1 has parent 5"]),
        (["count", "--lower=1,0", "--upper", "3"], ["cycle"]),
        (["count", "--lower", "6", "--upper", "7", "--singularities", "4"], ["parity"]),
        (["count", "--lower", "6", "--upper", "7", "--singularities", "99"], ["out of range"]),
        (["count", "--lower", "x", "--upper", "2"], ["--lower"]),
        (["count", "--upper", "2"], ["--lower"]),
        (["candidates", "--lower=-1,5", "--upper", "3"], ["contour 1"]),
    ],
)
def test_bad_input_exits_2_with_one_line(args, words):
    r = run(*args)
    assert r.returncode == 2, r
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("toposlice")
    for w in words:
        assert w in lines[0]
    assert "Traceback" not in r.stderr and "panic" not in r.stderr


def test_version_and_help():
    r = run("--version")
    assert r.returncode == 0 and r.stdout.startswith("toposlice ")
    r = run("--help")
    assert r.returncode == 0
    for cmd in ("count", "candidates", "tables"):
        assert cmd in r.stdout
    r = run("count", "--help")
    assert "--singularities" in r.stdout and "--json" in r.stdout
    r = run()
    assert r.returncode == 2


def test_candidates_listing(capsys):
    assert main(["candidates", "--lower", "2", "--upper", "2"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("lower 2 flat, upper 2 flat: 2 candidates with 0 singular points")
    assert len(out) == 3
    assert main(["candidates", "--lower", "3", "--upper", "4", "--limit", "2", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data) == 2 and data[0]["singularities"] == 1
    assert main(["candidates", "--lower", "3", "--upper", "4", "--limit", "2"]) == 0
    assert "(58 more" in capsys.readouterr().out


def test_unwritable_output_is_one_line(tmp_path):
    r = run("convert", str(tmp_path / "missing.json"), "-o", str(tmp_path / "x.json"))
    assert r.returncode == 2 and "no such file" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    src = tmp_path / "a.json"
    src.write_text('{"format": "toposlice-contours", "version": 1, "slices": []}')
    r = run("convert", str(src), "-o", str(tmp_path / "no" / "dir" / "x.json"))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


def test_reconstruct_joins_and_progress(tmp_path):
    from toposlice.demo import sample_stacks

    src = tmp_path / "branch.json"
    sample_stacks()["branch"].save(src)
    out = tmp_path / "b.stl"
    r = run("reconstruct", str(src), "-o", str(out), "--joins", "bridge", "--progress", "on")
    assert r.returncode == 0, r.stderr
    assert "interspaces" in r.stderr and "done" in r.stderr  # the bar, on standard error
    assert "closed, oriented, manifold" in r.stdout and out.exists()
    r = run("reconstruct", str(src), "-o", str(out), "--progress", "off")
    assert r.returncode == 0 and r.stderr == ""
    r = run("reconstruct", str(src), "-o", str(out), "--joins", "glue")
    assert r.returncode == 2 and "morph" in r.stderr and "Traceback" not in r.stderr
