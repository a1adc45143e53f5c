"""The monitor page in a real headless browser (Chromium from the system's packages, driven by Playwright):
a live dock mission, pause/step/resume from the page, and the replay of a recorded failure."""

from __future__ import annotations

import json
import urllib.request

import pytest
from monitor_support import DOCK, LOG, Child, figures_dir, timeline_statuses

from iauv.executive.display import build_for_display, preorder
from iauv.executive.loader import load_mission
from iauv.tools.recorder import read_log

STATUS_JS = "() => [...document.querySelectorAll('.node')].map(n => [n.title, n.dataset.status])"


def _t(page) -> float:
    return float(page.inner_text("#t"))


def _api_t(url: str) -> float:
    with urllib.request.urlopen(url + "api/state", timeout=10) as answer:
        return json.loads(answer.read())["t_s"]


def test_the_live_page_of_a_dock_run_shows_every_node_its_changing_statuses_and_the_final_status(browser):
    nodes = len(preorder(build_for_display(load_mission(DOCK)).root))
    child = Child(["run", str(DOCK), "--perception", "model", "--seed", "1", "--quiet", "--monitor",
                   "--paused"])
    try:
        url = child.url()
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.goto(url)
        page.wait_for_selector("body[data-ready=true]")
        assert page.locator(".node").count() == nodes
        first = page.evaluate(STATUS_JS)
        assert {status for _, status in first} == {"INVALID"}     # held before the first tick

        page.click("#step")                                        # one tick, and held again
        page.wait_for_function("document.getElementById('tick').textContent === '1'")
        assert page.get_attribute(".node[data-index='0']", "data-status") == "RUNNING"
        held_t = _t(page)

        assert page.input_value("#pace") == "1"                 # real time unless asked otherwise
        page.select_option("#pace", "5")   # paced, so the pause below lands mid-mission on any machine
        page.click("#resume")
        page.wait_for_function(f"parseFloat(document.getElementById('t').textContent) > {held_t + 8}")
        page.click("#pause")
        page.wait_for_selector("body[data-paused=true]")
        paused_t = _api_t(url)
        page.wait_for_timeout(1500)                                # mission time stands still
        assert _api_t(url) == paused_t
        assert _t(page) == pytest.approx(paused_t, abs=0.006)
        middle = dict(page.evaluate(STATUS_JS))
        folder = figures_dir()
        if folder is not None:
            page.screenshot(path=str(folder / "monitor_live.png"), full_page=True)
        page.click("#resume")
        page.wait_for_selector("body[data-stream=ended]", timeout=300_000)
        assert child.wait() == 0
        final = dict(page.evaluate(STATUS_JS))
        # the statuses changed as the mission went on: mapped, then approaching, then docked
        assert middle["Docking mission"] == "RUNNING"
        assert middle["Docking mission/Find the panel"] == "SUCCESS"
        assert middle["Docking mission/Docking attempts/sequence/push"] == "INVALID"
        assert sum(status == "RUNNING" for status in middle.values()) >= 3
        assert final["Docking mission"] == "SUCCESS" == page.inner_text("#root-status")
        assert final["Docking mission/Docking attempts/sequence/push"] == "SUCCESS"
        assert _t(page) > paused_t
        page.close()
    finally:
        child.stop()


@pytest.mark.parametrize("times", [(9.05, 12.75, 15.6)])   # the checked-in log: homing 12.6-15.6 s
def test_the_replay_page_scrubbed_to_three_times_shows_the_timelines_statuses(browser, capsys, times):
    paths = [n["path"] for n in read_log(LOG).tree]
    child = Child(["monitor", str(LOG), "--port", "0"])
    try:
        url = child.url()
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.goto(url)
        page.wait_for_selector("body[data-ready=true]")
        assert [title for title, _ in page.evaluate(STATUS_JS)] == paths
        for t_s in times:
            expected = timeline_statuses(LOG, capsys, t_s)
            move = "(s, t) => { s.value = t; s.dispatchEvent(new Event('input')); }"   # the user's drag
            page.eval_on_selector("#slider", move, t_s)
            page.wait_for_function(f"document.body.dataset.shownT === '{t_s}'")
            shown = dict(page.evaluate(STATUS_JS))
            assert shown == {path: expected.get(path, "INVALID") for path in paths}, t_s
            if t_s == 12.75:
                assert page.inner_text("#phase") == "Homing"
        guard = page.locator(".node[title$='/guard'] .why")
        assert "PANEL_LOST" in guard.inner_text()
        assert page.inner_text("#root-status") == "FAILURE"
        folder = figures_dir()
        if folder is not None:
            page.screenshot(path=str(folder / "monitor_replay_panel_lost.png"), full_page=True)
        page.close()
    finally:
        child.stop()
