"""The Studies panel (static/studies.js) in real headless Chromium, against the session's server.

The server keeps its studies in the tests' temporary database (the fixture ``server_url``
checks it); the studies of one test are told apart from the others' by a unique name.
"""

from __future__ import annotations

import json
import os
import sqlite3
import urllib.error
import urllib.request
import uuid
from pathlib import Path
from urllib.parse import parse_qs, urlparse

import pytest
from conftest import wait_until

FT_MIN = 0.3048 / 60


def api(server_url: str, method: str, path: str, body=None):
    """(status, JSON answer or None) of a request made outside the page (another client)."""
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(server_url + path, data=data, method=method,
                                 headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            text = r.read()
            return r.status, json.loads(text) if text else None
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read() or b"null")


def unique(prefix: str) -> str:
    return f"{prefix} {uuid.uuid4().hex[:8]}"


def open_panel(explorer, query: str = ""):
    """The explorer with its Studies panel open; `cmp:study` events collected in window.studyEvents."""
    explorer.open(query)
    page = explorer.page
    wait_until(page, "() => Boolean(window.cmpExplorer.studies) && "
               "!document.getElementById('studies-button').disabled")
    page.evaluate("window.studyEvents = []; document.addEventListener('cmp:study', "
                  "(e) => window.studyEvents.push(e.detail))")
    page.click("#studies-button")
    assert page.get_attribute("#studies-button", "aria-expanded") == "true"
    assert page.locator("#studies-panel").is_visible()
    return page


def events(page) -> int:
    return page.evaluate("window.studyEvents.length")


def wait_event(page, before: int, action: str) -> dict:
    """The `cmp:study` event after the first `before`, which must be `action`."""
    wait_until(page, "n => window.studyEvents.length > n", before)
    detail = page.evaluate("n => window.studyEvents[n]", before)
    assert detail["action"] == action, (detail, page.inner_text("#studies-panel"))
    return detail["study"]


def save_as(page, name: str) -> dict:
    before = events(page)
    page.click("#studies-save-as")
    assert page.locator("#studies-name-form").is_visible()
    page.fill("#studies-name", name)
    page.click("#studies-name-ok")
    study = wait_event(page, before, "saved")
    assert page.locator("#studies-name-form").is_hidden()
    return study


def item(page, name: str):
    """The list entry of the study `name` (on the list's first page)."""
    loc = page.locator("#studies-list > li").filter(has=page.locator(".studies-open", has_text=name))
    loc.first.wait_for()
    return loc


def press(page, selector: str, key: str, times: int) -> None:
    page.locator(selector).focus()
    for _ in range(times):
        page.keyboard.press(key)


def only_console_errors_of(page, status: int) -> None:
    """Nothing went wrong but the responses with HTTP `status` the test caused on purpose."""
    assert all(f"status of {status}" in m for m in page.problems.console), page.problems.console
    assert all(f.endswith(f"HTTP {status}") for f in page.problems.failed), page.problems.failed


def test_a_saved_study_restores_sliders_units_options_and_url(explorer, server_url, artifacts_dir):
    page = open_panel(explorer)
    assert "No study open" in page.inner_text("#studies-current")
    press(page, "#slider-process-carrier_speed", "ArrowRight", 10)
    page.check("#units-si")
    page.select_option("#opt-friction", "dynamic")
    explorer.settle()
    saved_params = explorer.state()
    slider_position = page.input_value("#slider-process-carrier_speed")
    name = unique("Fast carrier")
    study = save_as(page, name)
    assert f"Saved as “{name}”" in page.inner_text("#studies-status")
    assert name in page.inner_text("#studies-current")
    # the server keeps it in the tests' database, with the whole state
    database = Path(os.environ["CMP_EXPLORER_DATABASE"].removeprefix("sqlite:///"))
    with sqlite3.connect(database) as conn:
        assert conn.execute("SELECT count(*) FROM studies WHERE name = ?", (name,)).fetchone()[0] == 1
    status, stored = api(server_url, "GET", f"/api/studies/{study['id']}")
    assert status == 200 and stored["version"] == 1
    assert stored["state"]["version"] == 1
    assert stored["state"]["explorer"] == {"params": saved_params, "units": "si"}
    assert stored["state"]["plots"]["options"]["friction"] == "dynamic"
    assert "form" in stored["state"]["monitor"]

    # move away from it: another pad speed and carrier speed, other units and friction model
    press(page, "#slider-process-pad_speed", "ArrowRight", 20)
    press(page, "#slider-process-carrier_speed", "ArrowLeft", 25)
    page.check("#units-eng")
    page.select_option("#opt-friction", "steady")
    explorer.settle()
    assert explorer.state() != saved_params

    before = events(page)
    item(page, name).locator(".studies-open").click()
    wait_event(page, before, "opened")
    explorer.settle()
    assert explorer.state() == saved_params
    assert page.is_checked("#units-si") and page.input_value("#opt-friction") == "dynamic"
    carrier = saved_params["process"]["carrier_speed"]
    assert page.input_value("#slider-process-carrier_speed") == slider_position != "250"
    assert float(page.input_value("#ctl-process-carrier_speed")) == pytest.approx(carrier, rel=1e-4)
    assert float(page.input_value("#ctl-process-pad_speed")) == pytest.approx(1.016)  # back to its default
    query = parse_qs(urlparse(page.url).query)
    assert query["units"] == ["si"] and query["sim.friction"] == ["dynamic"]
    assert float(query["process.carrier_speed"][0]) == pytest.approx(carrier, rel=1e-11)
    assert "process.pad_speed" not in query
    assert f"Opened “{name}”" in page.inner_text("#studies-status")
    page.screenshot(path=str(artifacts_dir / "studies-panel.png"))
    page.problems.assert_none()


def test_rename_and_delete_with_a_confirmation(explorer, server_url):
    page = open_panel(explorer)
    name, new_name = unique("Draft"), unique("Renamed")
    study = save_as(page, name)
    before = events(page)
    item(page, name).get_by_role("button", name=f"Rename “{name}”").click()
    assert page.input_value("#studies-name") == name
    assert "New name" in page.inner_text("#studies-name-label")
    page.fill("#studies-name", new_name)
    page.press("#studies-name", "Enter")
    wait_event(page, before, "renamed")
    assert f"“{new_name}” (version 2)" in page.inner_text("#studies-current")  # the open study, renamed
    assert item(page, new_name).count() == 1
    assert page.locator("#studies-list > li", has_text=name).count() == 0
    assert api(server_url, "GET", f"/api/studies/{study['id']}")[1]["name"] == new_name

    entry = item(page, new_name)
    entry.get_by_role("button", name=f"Delete “{new_name}”").click()
    confirm = item(page, new_name).locator(".studies-confirm")
    assert confirm.is_visible() and "for good" in confirm.inner_text()
    assert api(server_url, "GET", f"/api/studies/{study['id']}")[0] == 200  # nothing deleted yet
    confirm.get_by_role("button", name="Keep it").click()
    wait_until(page, "() => !document.querySelector('.studies-confirm')")
    assert api(server_url, "GET", f"/api/studies/{study['id']}")[0] == 200

    before = events(page)
    item(page, new_name).get_by_role("button", name=f"Delete “{new_name}”").click()
    item(page, new_name).get_by_role("button", name="Delete for good").click()
    wait_event(page, before, "deleted")
    assert api(server_url, "GET", f"/api/studies/{study['id']}")[0] == 404
    # the list is fetched again after the delete: its entry goes once that answer is in
    wait_until(page, "(n) => ![...document.querySelectorAll('#studies-list > li')]"
                     ".some((li) => li.textContent.includes(n))", new_name)
    assert "No study open" in page.inner_text("#studies-current")
    assert f"Deleted “{new_name}”" in page.inner_text("#studies-status")
    page.problems.assert_none()


def test_export_then_import_gives_an_equal_study(explorer, server_url, artifacts_dir):
    page = open_panel(explorer, "friction.mu_c=0.31&process.pressure=15000&sim.duration=90")
    name = unique("Exported")
    study = save_as(page, name)
    with page.expect_download() as info:
        item(page, name).get_by_role("button", name=f"Export “{name}”").click()
    download = info.value
    assert download.suggested_filename.endswith(".cmp-study.json")
    path = artifacts_dir / "exported-study.cmp-study.json"
    download.save_as(str(path))
    exported = json.loads(path.read_text())
    assert exported["format"] == "cmp-explorer-study" and exported["name"] == name

    page.click("#reset-button")  # the page moves away before the file comes back
    explorer.settle()
    before = events(page)
    page.set_input_files("#studies-import", str(path))
    imported = wait_event(page, before, "opened")
    explorer.settle()
    assert imported["id"] != study["id"] and imported["version"] == 1
    assert f"Imported “{name}”" in page.inner_text("#studies-status")
    original = api(server_url, "GET", f"/api/studies/{study['id']}")[1]
    copy = api(server_url, "GET", f"/api/studies/{imported['id']}")[1]
    assert copy["state"] == original["state"] and copy["name"] == original["name"]
    assert copy["created"] == original["created"]
    params = explorer.state()
    assert params["friction"]["mu_c"] == 0.31 and params["process"]["pressure"] == 15000
    assert page.evaluate("window.cmpExplorer.state.sim.duration") == 90

    # a file that is not an exported study: the server's reason is shown
    bad = artifacts_dir / "not-a-study.json"
    bad.write_text(json.dumps({"format": "cmp-explorer-study", "format_version": 1, "name": "x"}))
    page.set_input_files("#studies-import", str(bad))
    error = page.locator("#studies-error")
    error.wait_for()
    assert "not-a-study.json could not be imported" in error.inner_text()
    assert "state" in error.inner_text()
    only_console_errors_of(page, 422)


def test_a_stale_save_offers_reload_or_save_as_new(explorer, server_url):
    page = open_panel(explorer)
    name = unique("Shared")
    study = save_as(page, name)
    # someone else saves the same study meanwhile
    status, theirs = api(server_url, "GET", f"/api/studies/{study['id']}")
    theirs["state"]["explorer"]["params"]["friction"]["mu_c"] = 0.42
    status, info = api(server_url, "PUT", f"/api/studies/{study['id']}",
                       {"state": theirs["state"], "version": 1})
    assert status == 200 and info["version"] == 2

    press(page, "#slider-process-pressure", "ArrowRight", 3)
    explorer.settle()
    page.click("#studies-save")
    error = page.locator("#studies-error")
    error.wait_for()
    text = error.inner_text()
    assert "changed elsewhere" in text and "not overwritten" in text
    assert "version" in text and "the current version 2" in text  # the server's message and allowed value
    assert page.locator("#studies-reload").is_visible() and page.locator("#studies-save-new").is_visible()
    assert api(server_url, "GET", f"/api/studies/{study['id']}")[1]["version"] == 2  # theirs is kept

    before = events(page)
    page.click("#studies-reload")
    wait_event(page, before, "opened")
    explorer.settle()
    assert explorer.state()["friction"]["mu_c"] == 0.42
    assert "(version 2)" in page.inner_text("#studies-current")
    assert error.is_hidden()
    before = events(page)
    page.click("#studies-save")  # from the current version it goes through
    assert wait_event(page, before, "saved")["version"] == 3

    # or keep one's own as a new study
    api(server_url, "PUT", f"/api/studies/{study['id']}", {"name": name + " (theirs)", "version": 3})
    page.click("#studies-save")
    page.locator("#studies-save-new").wait_for()
    page.click("#studies-save-new")
    assert page.input_value("#studies-name") == f"{name} (copy)"
    before = events(page)
    page.click("#studies-name-ok")
    copy = wait_event(page, before, "saved")
    assert copy["id"] != study["id"]
    kept = api(server_url, "GET", f"/api/studies/{copy['id']}")[1]["state"]
    assert kept["explorer"]["params"] == explorer.state()
    only_console_errors_of(page, 409)


def test_a_bad_name_shows_the_servers_field_and_allowed_text(explorer):
    page = open_panel(explorer)
    page.click("#studies-save")  # no open study yet: Save asks for a name
    assert page.locator("#studies-name-form").is_visible()
    page.fill("#studies-name", "two\tlines")
    page.click("#studies-name-ok")
    error = page.locator("#studies-error")
    error.wait_for()
    text = error.inner_text()
    assert "name: must not contain control characters" in text
    assert "(allowed: one line of printable text)" in text
    assert page.locator("#studies-name-form").is_visible()  # to correct the name
    only_console_errors_of(page, 422)


def test_the_list_is_paged_newest_first(explorer, server_url):
    prefix = unique("Paged")
    for i in range(22):
        body = {"name": f"{prefix} {i:02d}", "state": {"version": 1}}
        assert api(server_url, "POST", "/api/studies", body)[0] == 201
    page = open_panel(explorer)
    total = api(server_url, "GET", "/api/studies?limit=1")[1]["total"]
    wait_until(page, "() => document.getElementById('studies-range').textContent !== ''")
    assert page.inner_text("#studies-range") == f"1–20 of {total}"
    names = page.locator("#studies-list .studies-open").all_inner_texts()
    assert names[:20] == [f"{prefix} {i:02d}" for i in range(21, 1, -1)]
    assert page.is_disabled("#studies-prev") and page.is_enabled("#studies-next")
    page.click("#studies-next")
    wait_until(page, "() => document.getElementById('studies-range').textContent.startsWith('21')")
    names = page.locator("#studies-list .studies-open").all_inner_texts()
    assert names[:2] == [f"{prefix} 01", f"{prefix} 00"]
    assert page.is_enabled("#studies-prev")
    page.keyboard.press("Escape")  # closes the panel, the focus back on its button
    assert page.locator("#studies-panel").is_hidden()
    assert page.evaluate("document.activeElement.id") == "studies-button"
    page.problems.assert_none()


def test_the_monitors_uploaded_log_comes_back_with_its_analysis(explorer, server_url, artifacts_dir):
    page = open_panel(explorer)
    page.click("#studies-close")
    page.locator("#monitor-view").scroll_into_view_if_needed()
    wait_until(page, "() => window.cmpExplorer.monitor.runs >= 1 && !window.cmpExplorer.monitor.controller",
               timeout=60_000)
    page.fill("#mon-step-time", "30")
    with page.expect_download() as info:
        page.click("#mon-export")
    log = artifacts_dir / "study-torque-log.csv"
    info.value.save_as(str(log))
    runs = page.evaluate("window.cmpExplorer.monitor.runs")
    page.set_input_files("#mon-file", str(log))
    wait_until(page, "n => window.cmpExplorer.monitor.runs > n && !window.cmpExplorer.monitor.controller",
               runs, timeout=60_000)
    analysed = page.evaluate("window.cmpExplorer.monitor.last.events")
    assert analysed and analysed[0]["kind"] == "friction_step"
    page.click("#studies-button")
    name = unique("Logged run")
    study = save_as(page, name)
    state = api(server_url, "GET", f"/api/studies/{study['id']}")[1]["state"]["monitor"]
    assert state["log"] == {"name": log.name, "csv": log.read_text()}
    assert state["summary"]["source"] == f"uploaded {log.name}" and state["summary"]["events"] == analysed
    assert state["form"]["step-time"] == "30"

    # a fresh page: the log is analysed again on opening, with the same result
    page = open_panel(explorer)
    before = events(page)
    item(page, name).locator(".studies-open").click()
    wait_event(page, before, "opened")
    assert page.evaluate("window.cmpExplorer.monitor.label") == f"uploaded {log.name}"
    assert page.evaluate("window.cmpExplorer.monitor.last.events") == analysed
    assert page.input_value("#mon-step-time") == "30"
    page.problems.assert_none()


SETUP = """
  const studies = await import('/static/studies.js');
  const made = [];
  const log = [];
  const part = (name, value) => {
    const p = { name, value, save: () => p.value, load: (v) => { log.push([name, v]); p.value = v; } };
    made.push(studies.registerStatePart(p));
    return p;
  };
"""


def test_state_parts_register_save_and_load_in_order(page, server_url):
    page.goto(server_url + "/api/health")
    out = page.evaluate("async () => {" + SETUP + """
      const a = part('alpha', { x: 1 }), b = part('beta', [1, 2]);
      const refused = [];
      for (const bad of [{ name: 'alpha', save() {}, load() {} }, { name: 'version', save() {}, load() {} },
                         { name: 'gamma', save: 1, load() {} }, {}]) {
        try { studies.registerStatePart(bad); } catch (e) { refused.push(e.message); }
      }
      const saved = studies.collectState();
      a.value = 'changed'; b.value = 'changed';
      const failures = await studies.applyState({ version: 1, alpha: { x: 5 }, compare: [{ pinned: 3 }] });
      const afterLoad = { a: a.value, b: b.value ?? null };
      const resaved = studies.collectState();
      let wrongVersion = null;
      try { await studies.applyState({ version: 2, alpha: 1 }); } catch (e) { wrongVersion = e.message; }
      made.forEach((unregister) => unregister());
      return { refused, saved, failures, afterLoad, log: log.map(([n, v]) => [n, v ?? null]), resaved,
               wrongVersion, empty: studies.collectState() };
    }""")
    assert len(out["refused"]) == 4 and "registered already" in out["refused"][0]
    assert out["saved"] == {"version": 1, "alpha": {"x": 1}, "beta": [1, 2]}
    assert out["failures"] == []
    # every registered part is loaded, in order; one the study lacks gets undefined (its starting state)
    assert out["log"] == [["alpha", {"x": 5}], ["beta", None]]
    assert out["afterLoad"] == {"a": {"x": 5}, "b": None}
    # a part no page view reads is saved back as it came
    assert out["resaved"] == {"version": 1, "alpha": {"x": 5}, "compare": [{"pinned": 3}]}
    assert "format version 2" in out["wrongVersion"]
    assert out["empty"] == {"version": 1, "compare": [{"pinned": 3}]}
