"""Campaign inputs as untrusted input: runs.csv rows unique by seed, a corrupted runs.csv refused with one
line, command-line values bounded, and worker processes that die with their campaign, however it ends;
runs.csv and the campaign's folder: only a newline ends a row, numbers bounded by their unit, text cells
without control characters, a damaged folder refused with one line, nothing recorded lost, and no file
written outside the folder through a link (docs/hardening.md, "A campaign's folder as untrusted input")."""

from __future__ import annotations

import json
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


# ---------------------------------------------------------------------------------------------------------
# runs.csv and the campaign's folder as untrusted input: nothing recorded lost, no write outside the folder


def folder(finished: Path, tmp_path: Path, runs: bytes | str | None = None) -> Path:
    """A copy of the finished campaign's folder, its runs.csv replaced by ``runs`` when given."""
    out = tmp_path / "c"
    out.mkdir()
    (out / "campaign.json").write_bytes((finished / "campaign.json").read_bytes())
    data = (finished / "runs.csv").read_bytes() if runs is None else runs
    (out / "runs.csv").write_bytes(data.encode("utf-8") if isinstance(data, str) else data)
    return out


def resume(out: Path, capsys, *extra: str) -> tuple[int, str, str]:
    code = main(["campaign", MISSION, "--runs", "3", "--seed", "7", "--out", str(out), "--quiet",
                 "--workers", "1", *extra])
    captured = capsys.readouterr()
    return code, captured.out, captured.err.strip()


def set_cell(text: str, line: int, column: str, value: str) -> str:
    """``text`` (a runs.csv) with one cell replaced (line numbers as in the file, the header is line 1)."""
    lines = text.splitlines(keepends=True)
    cells = lines[line - 1].rstrip("\n").split(",")
    cells[COLUMNS.index(column)] = value
    lines[line - 1] = ",".join(cells) + "\n"
    return "".join(lines)


def refused(out: Path, capsys, name: str, before: bytes | None = None, line: int | None = None) -> str:
    """Resume in ``out``: exit 2, one line naming ``out/name`` (and the line), runs.csv left as it was."""
    before = (out / "runs.csv").read_bytes() if before is None else before
    code, _, err = resume(out, capsys)
    where = f"{out / name}:{line}:" if line is not None else f"{out / name}:"
    assert code == 2 and "\n" not in err and err.startswith(where), err
    assert "Traceback" not in err and len(err) < 400
    if (out / "runs.csv").is_file() and not (out / "runs.csv").is_symlink():
        assert (out / "runs.csv").read_bytes() == before
    return err


@pytest.mark.parametrize("char", ["\x0c", "\x0b", "\r", "\x1c", "\x1d", "\x1e", "\x85", "\u2028", "\u2029"])
def test_only_a_newline_ends_a_row_and_any_other_break_is_refused_with_its_line(char, finished, tmp_path,
                                                                                capsys):
    # str.splitlines broke line 3 at these: the reader took it for a row cut short, stopped there, and the
    # resume rewrote runs.csv without the rows after it.
    text = (finished / "runs.csv").read_text(encoding="utf-8")
    out = folder(finished, tmp_path, set_cell(text, 3, "status", f"SUC{char}CESS"))
    err = refused(out, capsys, "runs.csv", line=3)
    assert "control character" in err and "'status'" in err


def test_a_runs_csv_with_cr_line_ends_is_refused_not_emptied(finished, tmp_path, capsys):
    text = (finished / "runs.csv").read_text(encoding="utf-8")
    out = folder(finished, tmp_path, text.replace("\n", "\r"))
    refused(out, capsys, "runs.csv", line=1)


def test_crlf_line_ends_are_read(finished, tmp_path):
    text = (finished / "runs.csv").read_text(encoding="utf-8")
    out = folder(finished, tmp_path, text.replace("\n", "\r\n"))
    assert read_rows(out / "runs.csv") == read_rows(finished / "runs.csv")


def test_a_whole_last_row_without_its_newline_is_kept_not_run_again(finished, tmp_path):
    text = (finished / "runs.csv").read_text(encoding="utf-8")
    out = folder(finished, tmp_path, text.rstrip("\n"))
    result = run_campaign(SPEC, 3, out, workers=1, progress=False, plots=False)
    assert result.ran == 0
    assert read_rows(out / "runs.csv") == read_rows(finished / "runs.csv")   # the wall clocks too
    assert (out / "runs.csv").read_bytes() == (finished / "runs.csv").read_bytes()


def test_a_rewrite_that_would_not_read_back_whole_is_refused_and_the_file_kept(finished, tmp_path):
    path = tmp_path / "runs.csv"
    path.write_bytes((finished / "runs.csv").read_bytes())
    rows = read_rows(path)
    rows[0]["scenario"] = "two\nlines"     # a cell the reader refuses: written, it would not read back
    with pytest.raises(CommandLineError, match=r"runs\.csv\.tmp:2: "):
        write_rows(path, rows)
    assert path.read_bytes() == (finished / "runs.csv").read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs.csv"]


@pytest.mark.parametrize("column, value", [
    ("homing_x_m", "1.7e308"), ("start_x_m", "1.7e308"), ("docking_time_s", "1.7e308"),
    ("sim_time_s", "1.7e308"), ("homing_yaw_rad", "-2e3"), ("arm_error_true_m", "2e5"),
    ("wall_time_s", "1e8"), ("docking_attempts", "9" * 4000), ("dockings", "10000000000000"),
    ("docking_time_s", "-1.0"), ("arm_waypoints", "-1"), ("seed", "+7"),
])
def test_numbers_beyond_their_unit_bound_are_refused_naming_the_column(column, value, finished, tmp_path,
                                                                       capsys):
    text = (finished / "runs.csv").read_text(encoding="utf-8")
    out = folder(finished, tmp_path, set_cell(text, 2, column, value))
    err = refused(out, capsys, "runs.csv", line=2)
    assert f"'{column}'" in err


def test_numbers_at_their_unit_bound_are_read_and_summarised(finished, tmp_path, capsys):
    text = (finished / "runs.csv").read_text(encoding="utf-8")
    for line, sign in ((2, ""), (3, "-")):
        for column, value in (("homing_x_m", "1e5"), ("start_x_m", "1e5"), ("homing_yaw_rad", "1e3")):
            text = set_cell(text, line, column, sign + value)
        for column, value in (("docking_time_s", "1e7"), ("sim_time_s", "1e7"),
                              ("docking_attempts", str(10**12))):
            text = set_cell(text, line, column, value)
    out = folder(finished, tmp_path, text)
    code, _, err = resume(out, capsys)
    assert code in (0, 1) and err == ""
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["statistics"]["docking_time_s"]["max"] == 1e7


def test_the_duplicate_seed_check_is_linear(tmp_path):
    row = {c: None for c in COLUMNS}
    row.update(status="FAILURE", dockings=0, docking_attempts=0, arm_waypoints=0, failure_reasons="FAILED")
    text = format_row(row)
    rows = [f"{seed}{text}" for seed in range(30_000)]
    path = tmp_path / "runs.csv"
    path.write_text(",".join(COLUMNS) + "\n" + "".join(rows) + "".join(rows), encoding="utf-8")

    def too_slow(signum, frame):
        raise TimeoutError("reading 30 000 rows and their 30 000 duplicates took more than 20 s")

    previous = signal.signal(signal.SIGALRM, too_slow)
    signal.alarm(20)            # (the quadratic check took minutes)
    try:
        assert len(read_rows(path)) == 30_000
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


@pytest.mark.parametrize("damage", ["deep", "padded"])
def test_a_damaged_or_oversized_campaign_json_is_refused_with_one_line(damage, finished, tmp_path, capsys):
    out = folder(finished, tmp_path)
    spec = (out / "campaign.json").read_text(encoding="utf-8")
    # A nesting the JSON parser recursed into until RecursionError; a valid description padded past the
    # bound, which was read whole (600 MB of it took 1.5 GB).
    (out / "campaign.json").write_text("[" * 100_000 + "]" * 100_000 if damage == "deep" else
                                       spec + " " * (2 << 20), encoding="utf-8")
    err = refused(out, capsys, "campaign.json")
    assert ("not a campaign description" if damage == "deep" else "limited to") in err


@pytest.mark.parametrize("name", ["runs.csv", "summary.json", "campaign.lock", "campaign.json",
                                  "runs.csv.tmp"])
def test_a_directory_in_place_of_a_campaign_file_is_the_campaigns_own_error(name, finished, tmp_path, capsys):
    out = folder(finished, tmp_path)
    before = (out / "runs.csv").read_bytes()
    if (out / name).exists():
        (out / name).unlink()
    (out / name).mkdir()
    err = refused(out, capsys, name, before=before)
    assert "is a directory" in err


@pytest.fixture()
def victim(tmp_path: Path) -> Path:
    outside = tmp_path / "outside"
    outside.mkdir()
    path = outside / "victim.txt"
    path.write_bytes(b"PRECIOUS\n")
    return path


@pytest.mark.parametrize("name", ["runs.csv.tmp", "summary.json", "starts.png", "summary.json.tmp",
                                  "campaign.json.tmp"])
def test_a_link_in_place_of_an_output_is_replaced_and_its_target_never_written(name, finished, tmp_path,
                                                                               victim, capsys):
    if name.endswith(".png"):
        pytest.importorskip("matplotlib", reason="the figures need matplotlib (an optional extra)")
    out = folder(finished, tmp_path)
    (out / name).symlink_to(victim)
    code, _, err = resume(out, capsys)
    assert code in (0, 1) and err == ""
    assert victim.read_bytes() == b"PRECIOUS\n"
    if not name.endswith(".tmp"):
        assert (out / name).is_file() and not (out / name).is_symlink()
    assert not any(p.name.endswith(".tmp") or p.name.startswith(".figures") for p in out.iterdir())


def test_a_link_in_place_of_the_lock_is_refused_and_its_target_never_written(finished, tmp_path, victim,
                                                                             capsys):
    out = folder(finished, tmp_path)
    (out / "campaign.lock").symlink_to(victim)
    err = refused(out, capsys, "campaign.lock")
    assert "symbolic link" in err and victim.read_bytes() == b"PRECIOUS\n"


def test_a_link_in_place_of_campaign_json_is_refused_and_its_target_never_written(finished, tmp_path,
                                                                                  victim, capsys):
    out = folder(finished, tmp_path)
    spec = json.dumps(json.loads((out / "campaign.json").read_text(encoding="utf-8")))   # on one line
    victim.write_text(spec, encoding="utf-8")
    (out / "campaign.json").unlink()
    (out / "campaign.json").symlink_to(victim)
    refused(out, capsys, "campaign.json")
    assert victim.read_text(encoding="utf-8") == spec


@pytest.mark.parametrize("kind", ["fifo", "dev_zero", "link"])
def test_a_runs_csv_that_is_not_a_regular_file_is_refused_not_replaced(kind, finished, tmp_path, victim,
                                                                       capsys):
    out = folder(finished, tmp_path)
    (out / "runs.csv").unlink()
    if kind == "fifo":
        os.mkfifo(out / "runs.csv")
    else:
        victim.write_bytes((finished / "runs.csv").read_bytes())
        (out / "runs.csv").symlink_to("/dev/zero" if kind == "dev_zero" else victim)
    err = refused(out, capsys, "runs.csv", before=b"")
    assert "not a regular file" in err
    assert (out / "runs.csv").is_fifo() if kind == "fifo" else (out / "runs.csv").is_symlink()
    if kind == "link":
        assert victim.read_bytes() == (finished / "runs.csv").read_bytes()


def test_a_long_header_gives_a_short_error_line(finished, tmp_path, capsys):
    rows = (finished / "runs.csv").read_text(encoding="utf-8").splitlines(keepends=True)[1:]
    header = ",".join(["seed", *(f"c{i}" for i in range(100_000))]) + "\n"
    out = folder(finished, tmp_path, header + "".join(rows))
    err = refused(out, capsys, "runs.csv", line=1)
    assert "not a runs.csv of this version" in err


@pytest.mark.parametrize("column, value", [
    ("failure_reasons", "\x1b]0;owned\x07"), ("status", "SUC\x00CESS"), ("scenario", "\x1b[2J"),
    ("scenario", "a\u202eb"), ("status", "MAYBE"), ("status", "INTERRUPTED"), ("status", ""),
    ("failure_reasons", "not a reason"), ("failure_reasons", "PANEL_LOST;;TIMEOUT"),
    ("failure_reasons", "EXCEPTION_a-b"),
])
def test_text_cells_hold_no_control_character_and_only_statuses_and_reasons(column, value, finished,
                                                                            tmp_path, capsys):
    text = (finished / "runs.csv").read_text(encoding="utf-8")
    out = folder(finished, tmp_path, set_cell(text, 2, column, value))
    err = refused(out, capsys, "runs.csv", line=2)
    assert f"'{column}'" in err and "\x1b" not in err and "\x00" not in err


def test_the_reasons_a_campaign_writes_read_back(finished, tmp_path):
    text = (finished / "runs.csv").read_text(encoding="utf-8")
    text = set_cell(text, 2, "status", "ERROR")
    text = set_cell(text, 2, "failure_reasons", "EXCEPTION_JSONDecodeError")
    text = set_cell(text, 3, "failure_reasons", "PANEL_LOST;MISSION_TIMEOUT")
    path = tmp_path / "runs.csv"
    path.write_text(text, encoding="utf-8")
    rows = read_rows(path)
    assert rows[0]["failure_reasons"] == "EXCEPTION_JSONDecodeError"
    assert rows[1]["failure_reasons"] == "PANEL_LOST;MISSION_TIMEOUT"
