"""What the explorer's views say about themselves: presets and their headline, the rotary tool's
controls and captions, rounded slider values, stamped PNGs, lesson numbers in the page's units, and a
monitor that marks stale results and exports what it found.
"""

from __future__ import annotations

import csv
import io
import json

import pytest
from conftest import wait_until
from PIL import Image

PSI = 6894.757293168361


def test_a_picked_preset_stays_picked_and_the_patterned_one_shows_its_start_torques(explorer, page):
    explorer.open()
    page.select_option("#preset-select", "fig11_conditioning_factors")
    explorer.settle()
    assert page.input_value("#preset-select") == "fig11_conditioning_factors"
    assert page.locator("#headline-start").is_hidden()  # no pattern: the steady numbers are the story
    page.select_option("#preset-select", "heavily_patterned_wafer")
    assert explorer.settle()["ok"]
    note = page.locator("#headline-start")
    assert note.is_visible() and "torque-over-time" in note.inner_text()
    ms0 = page.evaluate("window.cmpExplorer.app.cache.data('simulate').series.spindle_torque[0]")
    # 20 % active area, exponent 2: the pattern factor 1/0.2 = 5 raises the torques about fivefold (eq. 34)
    assert ms0 / explorer.readout("spindle") == pytest.approx(5.0, rel=0.15)
    page.problems.assert_none()


def test_rotary_tool_has_its_speed_in_front_its_own_caption_and_no_stray_cursor(explorer, page):
    explorer.open("tool.kind=rotary")
    front = page.locator("#front-controls [data-path='tool.platen_speed']")
    assert front.is_visible()
    assert page.locator("#front-controls [data-path='process.pad_speed']").is_hidden()
    caption = page.inner_text("#card-velocity-field .explain")
    assert "platen" in caption and "+x" not in caption
    page.locator("#scene-3d").scroll_into_view_if_needed()
    page.wait_for_timeout(1500)  # the 3D view's clock would draw its cursor by now
    shapes = page.evaluate("(document.getElementById('plot-torque-time').layout.shapes || []).length")
    assert shapes == 0
    page.problems.assert_none()


def test_slider_steps_are_round_in_the_units_shown_and_in_the_url(explorer, page):
    explorer.open()
    page.locator("#slider-process-pressure").focus()
    for _ in range(3):
        page.keyboard.press("ArrowRight")
    assert explorer.settle()["ok"]
    shown = float(page.input_value("#ctl-process-pressure"))
    assert shown != 3 and round(shown, 2) == shown  # e.g. 3.12 psi, not 3.155
    stored = explorer.state()["process"]["pressure"] / PSI
    assert stored == pytest.approx(shown, abs=1e-9)
    page.locator("#slider-process-carrier_speed").focus()
    page.keyboard.press("ArrowRight")
    assert explorer.settle()["ok"]
    rpm = float(page.input_value("#ctl-process-carrier_speed"))
    assert round(rpm, 1) == rpm


def _export(explorer, page, artifacts_dir, kind: str, saved: str):
    """Click the Stribeck plot's `kind` export; the file it downloads, saved as `saved`."""
    explorer.open()
    with page.expect_download() as info:
        page.click(f"#card-stribeck [data-export={kind}]")
    assert info.value.suggested_filename == f"stribeck.{kind}"
    path = artifacts_dir / saved
    info.value.save_as(str(path))
    return path


def test_svg_export_is_the_plot_as_drawn(explorer, page, artifacts_dir):
    text = _export(explorer, page, artifacts_dir, "svg", "stribeck.svg").read_text()
    assert text.startswith("<svg") and "g(v), eq. (4)" in text  # the drawing with its legend
    page.problems.assert_none()


def test_png_export_is_stamped_with_the_title_and_settings(explorer, page, artifacts_dir):
    path = _export(explorer, page, artifacts_dir, "png", "stribeck-stamped.png")
    img = Image.open(path).convert("L")
    plot = page.locator("#plot-stribeck").bounding_box()
    assert img.height > 2 * plot["height"] + 40  # scale 2, plus the band with the title and the settings
    band = img.crop((0, 0, img.width, 80))
    assert band.getextrema()[0] < 100  # dark text in the band
    page.problems.assert_none()


def test_lesson_answer_numbers_come_in_the_units_of_the_plots(explorer, page):
    explorer.open("lesson=relative-velocity&step=1")
    page.click(".lesson-choice >> nth=1")
    page.click("#lesson-show")
    wait_until(page, "() => document.querySelector('#lesson-numbers .lesson-values')")
    text = page.inner_text("#lesson-numbers")
    assert "m/s" in text and "ft/min" in text, text
    page.problems.assert_none()


def test_monitor_marks_stale_results_names_the_failed_file_and_exports_its_findings(explorer, page, tmp_path):
    explorer.open()
    wait_until(page, "() => Boolean(window.cmpExplorer.monitor)")
    page.locator("#monitor-view").scroll_into_view_if_needed()
    wait_until(page, "() => window.cmpExplorer.monitor.runs >= 1 && !window.cmpExplorer.monitor.controller",
               timeout=60_000)
    step = page.locator("#mon-events tr[data-kind='friction_step'] td").nth(3).inner_text()
    assert "Δc0" in step and "N·m" in step
    with page.expect_download() as info:
        page.click("#mon-export-results-csv")
    rows = list(csv.reader(io.StringIO(open(info.value.path(), encoding="utf-8").read())))
    assert rows[1] == ["kind", "alarm [s]", "onset [s]", "value", "detail"] and rows[2][0] == "friction_step"
    assert "0000000" not in "".join(",".join(r) for r in rows)  # rounded to significant digits
    with page.expect_download() as info:
        page.click("#mon-export-results-json")
    doc = json.loads(open(info.value.path(), encoding="utf-8").read())
    assert [e["kind"] for e in doc["events"]] == ["friction_step", "conditioner_fault"]
    assert len(doc["estimate"]["c0"]) == len(doc["estimate"]["t_s"]) > 100
    # a malformed upload: the error names the file, the old results stay, dimmed
    bad = tmp_path / "broken.csv"
    bad.write_text("time_s,roller_torque_Nm\n0,abc\n")
    before = page.evaluate("window.cmpExplorer.monitor.runs")
    page.set_input_files("#mon-file", str(bad))
    wait_until(page, "n => window.cmpExplorer.monitor.runs > n", before, timeout=30_000)
    assert page.locator("#mon-error").is_visible()
    assert "broken.csv" in page.inner_text("#mon-status")
    assert "stale" in page.get_attribute("#monitor-view", "class")
    opacity = page.evaluate("getComputedStyle(document.getElementById('mon-plot-torques')).opacity")
    assert float(opacity) < 0.8
    # a recipe of steps gives the steady fit something to fit
    page.check("#mon-recipe-on")
    before = page.evaluate("window.cmpExplorer.monitor.runs")
    page.click("#mon-run")
    wait_until(page, "n => window.cmpExplorer.monitor.runs > n && !window.cmpExplorer.monitor.controller",
               before, timeout=90_000)
    assert page.locator("#mon-fit tbody tr").count() >= 3
    assert "stale" not in page.get_attribute("#monitor-view", "class")
