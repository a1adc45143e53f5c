"""Campaign inputs as untrusted input: runs.csv rows unique by seed, a corrupted runs.csv refused with one
line, command-line values bounded, and worker processes that die with their campaign, however it ends."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from iauv.errors import CommandLineError
from iauv.tools.campaign import COLUMNS, CampaignSpec, format_row, read_rows, run_campaign, write_rows
from iauv.tools.cli import main

ROOT = Path(__file__).resolve().parents[1]
MISSION = str(ROOT / "missions" / "dock.yaml")
SPEC = CampaignSpec(mission=MISSION, scenarios=(), perception="model", first_seed=7)


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    out = tmp_path_factory.mktemp("campaign")
    run_campaign(SPEC, 3, out, workers=1, progress=False, plots=False)
    return out


def lines_of(out: Path) -> list[str]:
    return (out / "runs.csv").read_text(encoding="utf-8").splitlines(keepends=True)


def test_a_duplicated_row_is_counted_once_on_resume(finished, tmp_path):
    out = tmp_path / "c"
    out.mkdir()
    (out / "campaign.json").write_bytes((finished / "campaign.json").read_bytes())
    lines = lines_of(finished)
    (out / "runs.csv").write_text("".join([*lines, lines[1]]), encoding="utf-8")
    assert len(read_rows(out / "runs.csv")) == 3
    result = run_campaign(SPEC, 3, out, workers=1, progress=False, plots=False)
    assert result.ran == 0
    assert result.summary["statistics"]["runs"] == 3
    assert len(lines_of(out)) == 4


def test_one_seed_with_two_different_results_is_refused_naming_both_lines(finished, tmp_path):
    rows = read_rows(finished / "runs.csv")
    other = dict(rows[0], status="FAILURE" if rows[0]["status"] != "FAILURE" else "SUCCESS")
    path = tmp_path / "runs.csv"
    write_rows(path, rows)
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(format_row(other))
    with pytest.raises(CommandLineError, match=rf"runs\.csv:5: seed {rows[0]['seed']} is also on line 2"):
        read_rows(path)


@pytest.mark.parametrize("damage", [
    lambda text: text.encode("utf-8")[:-40] + b"\xff\xfe" + text.encode("utf-8")[-40:],
    lambda text: text.replace(",SUCCESS,", ",SUCCESS,nan-ish,", 1).encode(),
    lambda text: text.encode().replace(b"\n", b"\n\x00", 1),
    lambda text: text.encode().replace(b"\n", b'\n"unterminated', 1),
])
def test_a_corrupted_runs_csv_is_refused_with_one_line(damage, finished, tmp_path, capsys):
    out = tmp_path / "c"
    out.mkdir()
    (out / "campaign.json").write_bytes((finished / "campaign.json").read_bytes())
    (out / "runs.csv").write_bytes(damage((finished / "runs.csv").read_text(encoding="utf-8")))
    code = main(["campaign", MISSION, "--runs", "3", "--seed", "7", "--out", str(out), "--quiet",
                 "--workers", "1"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.startswith(str(out / "runs.csv")) and "\n" not in err


def test_non_finite_numbers_in_runs_csv_are_refused(finished, tmp_path):
    rows = read_rows(finished / "runs.csv")
    path = tmp_path / "runs.csv"
    write_rows(path, rows)
    text = path.read_text(encoding="utf-8")
    header, first, *rest = text.splitlines(keepends=True)
    cells = first.rstrip("\n").split(",")
    cells[COLUMNS.index("sim_time_s")] = "inf"
    path.write_text(header + ",".join(cells) + "\n" + "".join(rest), encoding="utf-8")
    with pytest.raises(CommandLineError, match=r"runs\.csv:2: 'sim_time_s' is not a finite number"):
        read_rows(path)


@pytest.mark.parametrize("argv", [["--runs", "1000000000000"], ["--runs", "2", "--workers", "100000"],
                                  ["--runs", "2", "--timeout-s", "nan"],
                                  ["--runs", "2", "--seed", str(2**64)]])
def test_out_of_range_campaign_options_exit_2(argv, tmp_path, capsys):
    code = main(["campaign", MISSION, "--out", str(tmp_path / "c"), "--quiet", *argv])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1


def _children(pid: int) -> set[int]:
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.add(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc to find the worker processes")
@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGTERM])
def test_worker_processes_die_with_their_campaign(signum, tmp_path):
    command = [sys.executable, "-m", "iauv.tools.cli", "campaign", MISSION, "--runs", "40", "--workers", "2",
               "--perception", "images", "--out", str(tmp_path / "c"), "--quiet"]
    code = "import sys; from iauv.tools.cli import main; sys.exit(main(sys.argv[1:]))"
    campaign = subprocess.Popen([sys.executable, "-c", code, *command[3:]], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
    try:
        workers: set[int] = set()
        for _ in range(600):                 # wait (at most a minute) for the pool to start its workers
            workers = {p for p in _children(campaign.pid) if _alive(p)}
            if len(workers) >= 2:
                break
            time.sleep(0.1)
        assert len(workers) >= 2, "the campaign's workers did not start"
        campaign.send_signal(signum)
        campaign.wait(timeout=120)
        for _ in range(300):                 # they notice within a poll period or at once (PDEATHSIG)
            if not any(_alive(p) for p in workers):
                break
            time.sleep(0.1)
        left = [(Path("/proc") / str(p) / "cmdline").read_bytes()[:200] for p in workers if _alive(p)]
        assert not left
    finally:
        if campaign.poll() is None:
            campaign.kill()
            campaign.wait()
        for pid in workers:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
