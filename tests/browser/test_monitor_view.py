"""The Monitor view in real headless Chromium: synthesize and analyse, events on the time axis, CSV upload.

Short on purpose (the machine is shared): one synthetic run with the view's default events (a friction
step at 40 s and a conditioner stall at 80 s), one CSV with an error, one valid CSV.
"""

from __future__ import annotations

import urllib.request

from cmp_explorer.api.routes.monitor import SynthesisOptions
from conftest import wait_until

PLOTS = ["mon-plot-torques", "mon-plot-estimate", "mon-plot-stats", "mon-plot-spectrum"]


def open_monitor(explorer):
    explorer.open()
    page = explorer.page
    wait_until(page, "() => Boolean(window.cmpExplorer && window.cmpExplorer.monitor)")
    page.locator("#monitor-view").scroll_into_view_if_needed()
    return page


def runs(page) -> int:
    return page.evaluate("window.cmpExplorer.monitor.runs")


def test_synthesize_and_analyse_draws_the_plots_and_finds_the_events(explorer):
    messages = []  # plotly's warnings too (e.g. "Too many auto-margin redraws": a plot drawn over and over)
    explorer.page.on("console", lambda m: messages.append(m.text))
    page = open_monitor(explorer)
    # the run form offers what the server accepts (its schema), not bounds of its own
    props = SynthesisOptions.model_json_schema()["properties"]
    for field, box in (("dt", "#mon-dt"), ("duration", "#mon-duration")):
        assert float(page.get_attribute(box, "max")) == props[field]["maximum"]
        assert float(page.input_value(box)) == props[field]["default"]
    # the first analysis starts when the view comes into sight
    wait_until(page, "() => window.cmpExplorer.monitor.runs >= 1 && !window.cmpExplorer.monitor.controller",
               timeout=60_000)
    data = page.evaluate("window.cmpExplorer.monitor.last")
    kinds = [e["kind"] for e in data["events"]]
    assert kinds == ["friction_step", "conditioner_fault"], data["events"]
    step, fault = data["events"]
    assert 0.0 <= step["time_s"] - 40.0 <= 10.0 and abs(step["onset_s"] - 40.0) < 0.1
    assert fault["detail"] == "stall" and 0.0 <= fault["time_s"] - 80.0 <= 12.0
    # the events table and the marks on the time axis
    rows = page.locator("#mon-events tbody tr")
    assert rows.count() == 2 and rows.nth(0).get_attribute("data-kind") == "friction_step"
    for plot in PLOTS:
        assert page.locator(f"#{plot} .main-svg").count() >= 1, plot
    assert not [m for m in messages if "auto-margin" in m], messages
    shapes = page.evaluate("document.getElementById('mon-plot-estimate').layout.shapes.length")
    assert shapes >= 2 * 2 + 2  # alarm and onset of each event, and the true times
    # the band holds the estimate; c0 reads mu_c/theta = 0.35 before the step
    ok = page.evaluate("""() => { const d = window.cmpExplorer.monitor.last; let n = 0, bad = 0;
        for (let i = 0; i < d.t.length; i++) { if (d.t[i] < 10 || d.t[i] > 38) continue; n++;
          if (Math.abs(d.roller.c0[i] - 0.35) > 0.004) bad++; } return n > 100 && bad === 0; }""")
    assert ok
    # a new run with other events replaces the answer
    page.uncheck("#mon-fault-on")
    page.fill("#mon-step-delta", "-0.03")
    before = runs(page)
    page.click("#mon-run")
    wait_until(page, "n => window.cmpExplorer.monitor.runs > n && !window.cmpExplorer.monitor.controller",
               before, timeout=60_000)
    events = page.evaluate("window.cmpExplorer.monitor.last.events")
    assert [e["kind"] for e in events] == ["friction_step"] and events[0]["value"] < -0.02
    page.problems.assert_none()


def test_csv_upload_reports_line_and_column_and_analyses_a_valid_log(explorer, server_url, tmp_path):
    page = open_monitor(explorer)
    wait_until(page, "() => window.cmpExplorer.monitor.runs >= 1 && !window.cmpExplorer.monitor.controller",
               timeout=60_000)
    req = urllib.request.Request(server_url + "/api/monitor/synthesize?format=csv", method="POST",
                                 data=b'{"synthesis": {"duration": 30.0, "seed": 5, "events": [{"kind": '
                                      b'"friction_step", "time": 15.0, "delta_mu_c": 0.02}]}}',
                                 headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=30) as r:
        text = r.read().decode()
    rows = text.splitlines()
    rows[10] = rows[10].replace(rows[10].split(",")[1], "n/a", 1)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(rows) + "\n")
    good = tmp_path / "good.csv"
    good.write_text(text)
    before = runs(page)
    page.set_input_files("#mon-file", str(bad))
    wait_until(page, "n => window.cmpExplorer.monitor.runs > n", before, timeout=30_000)
    message = page.inner_text("#mon-error")
    assert "line 11" in message and "roller_torque_Nm" in message
    # the 422 of the bad file is the expected answer, not a page problem (the browser logs it too)
    page.problems.failed = [f for f in page.problems.failed if "/api/monitor/analyze" not in f]
    page.problems.console = [m for m in page.problems.console if "status of 422" not in m]
    before = runs(page)
    page.set_input_files("#mon-file", str(good))
    wait_until(page, "n => window.cmpExplorer.monitor.runs > n", before, timeout=30_000)
    assert page.locator("#mon-error").is_hidden()
    events = page.evaluate("window.cmpExplorer.monitor.last.events")
    assert [e["kind"] for e in events] == ["friction_step"] and abs(events[0]["onset_s"] - 15.0) < 0.1
    page.problems.assert_none()
