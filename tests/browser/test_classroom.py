"""The explorer in front of a class, in real headless Chromium: presenter mode, the printable summary of
a lesson run, Back and Forward through lesson steps, lesson quantities in the units on screen, CSV
exports in those units, and addresses that hold only values the page showed.

Screenshots go to ``test-artifacts/``.
"""

from __future__ import annotations

import csv
import io
from urllib.parse import parse_qs, urlparse

import pytest
from cmp_explorer.lessons import evaluate, load_lessons
from conftest import SIZES, lesson_text, no_sideways_overflow

from cmpmodel import Params, units

LESSONS = {x["id"]: x for x in load_lessons()}
FT_MIN = units.UNITS["ft/min"][1]


def query(page) -> dict:
    return {k: v[0] for k, v in parse_qs(urlparse(page.evaluate("location.href")).query).items()}


def shown_plots(page) -> list[str]:
    return page.evaluate("[...document.querySelectorAll('#plots .card[data-plot]')]"
                         ".filter(c => c.offsetParent !== null).map(c => c.dataset.plot)")


def boxes_overlap(a, b) -> bool:
    return a["x"] < b["x"] + b["width"] - 1 and b["x"] < a["x"] + a["width"] - 1 and \
        a["y"] < b["y"] + b["height"] - 1 and b["y"] < a["y"] + a["height"] - 1


#: The title of the velocity field's colorbar (the unit of |v_r| on screen).
COLORBAR = "document.getElementById('plot-velocity-field')._fullData[0].colorbar.title.text"


# The axis titles of a plot that touch one of its tick labels: [[title, tick label], ...].
TITLES_CLEAR_OF_TICKS = """(id) => {
  const gd = document.getElementById('plot-' + id);
  const box = (e) => e.getBoundingClientRect();
  const touch = (a, b) => a.left < b.right && b.left < a.right && a.top < b.bottom && b.top < a.bottom;
  const titles = [...gd.querySelectorAll('.infolayer g[class$="title"] text')].filter((t) => t.textContent);
  const ticks = [...gd.querySelectorAll('[class*="axislayer-above"] text')].filter((t) => t.textContent);
  const out = [];
  for (const t of titles) {
    for (const k of ticks) if (touch(box(t), box(k))) out.push([t.textContent, k.textContent]);
  }
  return out;
}"""


def significant(text: str) -> int:
    """Significant digits of a number as written ("0.000120" -> 2, "1.5e-07" -> 2)."""
    return len(text.lstrip("-").split("e")[0].replace(".", "").strip("0")) or 1


def answer_shown(explorer) -> None:
    explorer.wait_until("() => document.getElementById('lesson-numbers').dataset.after !== undefined"
                        " && document.querySelector('#lesson-numbers .lesson-values')")


# ----------------------------------------------------------------------------- presenter mode
@pytest.mark.parametrize("size", list(SIZES))
def test_presenter_mode_from_the_address_shows_the_lessons_plots_large_and_steps_by_keyboard(
        explorer, page, size, artifacts_dir):
    w, h = SIZES[size]
    page.set_viewport_size({"width": w, "height": h})
    spec = LESSONS["spindle-vs-roller"]
    explorer.open("lesson=spindle-vs-roller&present=1")
    explorer.settle()
    explorer.wait_until("() => document.documentElement.classList.contains('presenting')")
    page.wait_for_timeout(300)  # the plots take their presenter size on the next frame
    explorer.settle()
    assert shown_plots(page) == spec["plots"]
    for hidden in ("#controls", "#methods-table", ".topbar", "#scene-3d", "#monitor-view"):
        assert page.locator(hidden).first.is_hidden(), hidden
    assert page.locator("#presenter-bar").is_visible()
    assert no_sideways_overflow(page)
    # large type: the page's type is larger than outside presenter mode
    font = page.evaluate("parseFloat(getComputedStyle(document.documentElement).fontSize)")
    assert font >= (16 if size == "phone" else 19)
    # the plots share the screen: on a laptop and a projector both fit under the headline, side by side
    # or stacked, each larger than the explorer's own 300 px; nothing overlaps, nothing is cut off
    plot_boxes = [page.locator(f"#plot-{pid}").bounding_box() for pid in spec["plots"]]
    panel = page.locator("#lesson-panel").bounding_box()
    if size != "phone":
        for b in plot_boxes:
            assert b["height"] > 300 and b["y"] + b["height"] <= h + 1, (size, b)
            assert b["x"] + b["width"] <= panel["x"] + 1, (size, b, panel)
        assert not boxes_overlap(*plot_boxes)
    for pid in spec["plots"]:  # drawn at the size of its box
        size_drawn = page.evaluate("id => { const gd = document.getElementById('plot-' + id);"
                                   " return [gd._fullLayout.width, gd.clientWidth]; }", pid)
        assert abs(size_drawn[0] - size_drawn[1]) <= 2, (pid, size_drawn)
        # at the large type, an axis title keeps clear of its tick labels
        assert page.evaluate(TITLES_CLEAR_OF_TICKS, pid) == [], pid
    page.screenshot(path=str(artifacts_dir / f"presenter-lesson-{w}x{h}.png"))

    # → with no pick shows the answer; → again goes to the next prediction; ← back; 1-9 pick
    pr = spec["prediction"][0]
    page.keyboard.press("ArrowRight")
    answer_shown(explorer)
    assert page.locator("#lesson-verdict").inner_text().startswith("The answer:")
    assert query(page)["pick"] == "0"
    explorer.settle()
    assert explorer.state()["process"]["pad_speed"] == pytest.approx(pr["try"]["process"]["pad_speed"])
    page.keyboard.press("PageDown")
    explorer.wait_until("() => new URLSearchParams(location.search).get('step') === '2'")
    page.keyboard.press(str(spec["prediction"][1]["answer"] + 1))
    assert page.get_attribute(f"#lesson-choices button[data-choice='{spec['prediction'][1]['answer']}']",
                              "aria-pressed") == "true"
    page.keyboard.press("ArrowRight")
    answer_shown(explorer)
    assert "right" in page.get_attribute("#lesson-verdict", "class").split()
    page.keyboard.press("ArrowLeft")
    explorer.wait_until("() => new URLSearchParams(location.search).get('step') === '1'")
    assert "present" in query(page)
    # Esc leaves presenter mode: the sidebar and the top bar are back, the lesson stays open
    page.keyboard.press("Escape")
    explorer.wait_until("() => !document.documentElement.classList.contains('presenting')")
    assert "present" not in query(page)
    assert page.locator(".topbar").is_visible() and page.locator("#lesson-panel").is_visible()
    if size != "phone":
        assert page.locator("#controls").is_visible()
    page.problems.assert_none()


def test_presenter_button_in_the_explorer_shows_the_plots_on_screen_and_lets_the_teacher_choose(
        explorer, page, artifacts_dir):
    page.set_viewport_size({"width": 1920, "height": 1080})
    explorer.open()
    explorer.settle()
    page.click("#present-button")
    explorer.wait_until("() => document.documentElement.classList.contains('presenting')")
    chosen = query(page)["present"].split(",")
    assert chosen[0] == "torque-time" and 1 <= len(chosen) <= 4
    assert shown_plots(page) == chosen
    page.click("#presenter-plots summary")
    for pid in chosen:
        if pid != "torque-time":
            page.uncheck(f"#present-plot-{pid}")
    page.check("#present-plot-stribeck")
    explorer.wait_until("() => new URLSearchParams(location.search).get('present')"
                        " === 'torque-time,stribeck'")
    explorer.settle()
    page.click("#presenter-plots summary")  # closed again
    page.wait_for_timeout(300)
    assert shown_plots(page) == ["torque-time", "stribeck"]
    for pid in ("torque-time", "stribeck"):
        b = page.locator(f"#plot-{pid}").bounding_box()
        assert b["height"] > 420 and b["y"] + b["height"] <= 1080, (pid, b)
        assert page.evaluate("id => document.getElementById('plot-' + id)._fullData.length", pid) > 0
    page.screenshot(path=str(artifacts_dir / "presenter-explorer-1920x1080.png"))
    # the address is a bookmark: opened again, the same two plots in presenter mode
    url = page.url
    page.goto(url)
    explorer.wait_updated(0)
    explorer.wait_until("() => document.documentElement.classList.contains('presenting')")
    assert shown_plots(page) == ["torque-time", "stribeck"]
    page.click("#presenter-exit")
    explorer.wait_until("() => !document.documentElement.classList.contains('presenting')")
    assert len(shown_plots(page)) == 10
    page.problems.assert_none()


# ----------------------------------------------------------------------------- printable summary
def test_print_summary_lists_each_question_the_pick_the_models_numbers_and_the_settings(
        explorer, page, artifacts_dir):
    lesson_id = "spindle-vs-roller"
    spec = LESSONS[lesson_id]
    explorer.open(f"lesson={lesson_id}")
    explorer.settle()
    right = spec["prediction"][0]["answer"]
    page.click(f"#lesson-choices button[data-choice='{right}']")
    page.click("#lesson-show")
    answer_shown(explorer)
    page.click("#lesson-next")
    explorer.settle()
    wrong = (spec["prediction"][1]["answer"] + 1) % len(spec["prediction"][1]["choices"])
    page.click(f"#lesson-choices button[data-choice='{wrong}']")
    page.click("#lesson-show")
    answer_shown(explorer)
    page.click("#lesson-print")
    explorer.wait_until("() => document.querySelectorAll('#lesson-report .report-step').length > 0")
    steps = page.locator(f"#lesson-report [data-lesson='{lesson_id}'] .report-step")
    assert steps.count() == len(spec["prediction"])
    assert [steps.nth(i).get_attribute("data-result") for i in range(3)] == ["right", "wrong", "open"]
    for i in range(2):
        pr, model = spec["prediction"][i], evaluate(spec, i)
        item = steps.nth(i)
        assert item.locator("h3").inner_text() == lesson_text(pr["question"])
        pick = item.locator(".report-pick").inner_text()
        assert lesson_text(pr["choices"][right if i == 0 else wrong]) in pick
        assert ("Right" in pick) == (i == 0)
        numbers = item.locator(".report-numbers")
        assert float(numbers.get_attribute("data-before")) == pytest.approx(model["before"], rel=1e-12)
        assert float(numbers.get_attribute("data-after")) == pytest.approx(model["after"], rel=1e-12)
        assert "N·m" in numbers.inner_text() and "→" in numbers.inner_text()
        change = item.locator(".report-change").inner_text()
        assert "200 ft/min → 400 ft/min" in change, change  # the pad speed doubled, in the units on screen
        assert "Pressure 3 psi" in item.locator(".report-settings").inner_text()
        assert item.locator(".report-equation").inner_text() == pr["equation"]
    assert "Not answered" in steps.nth(2).inner_text()
    page.screenshot(path=str(artifacts_dir / "summary-1366x768.png"))

    # printed: the summary alone, no sidebar, no controls, no buttons
    page.emulate_media(media="print")
    rendered = page.evaluate("""() => Object.fromEntries(['.topbar', '#controls', 'main', '#lesson-panel',
        '.report-actions', '#lesson-report', '.report-step'].map(s => [s,
        document.querySelector(s).getClientRects().length > 0]))""")
    assert rendered["#lesson-report"] and rendered[".report-step"], rendered
    for sel in ('.topbar', '#controls', 'main', '#lesson-panel', '.report-actions'):
        assert not rendered[sel], (sel, rendered)
    assert page.evaluate("getComputedStyle(document.getElementById('lesson-report')).position") == "static"
    page.screenshot(path=str(artifacts_dir / "summary-print.png"), full_page=True)
    pdf = page.pdf(format="A4")
    assert pdf[:4] == b"%PDF" and len(pdf) > 5000
    page.emulate_media(media="screen")
    # the run is kept over a reload (the same tab); Esc closes the summary
    page.reload()
    explorer.wait_updated(0)
    page.click("#lesson-print")
    explorer.wait_until("() => document.querySelectorAll("
                        "'#lesson-report .report-step[data-result=wrong]').length")
    page.keyboard.press("Escape")
    assert page.locator("#lesson-report").is_hidden()
    page.problems.assert_none()


# ----------------------------------------------------------------------------- Back and Forward
def test_back_and_forward_step_through_the_lesson_with_each_steps_settings(explorer, page):
    spec = LESSONS["spindle-vs-roller"]
    explorer.open("process.pressure=27579.0291727")  # 4 psi before the lesson
    page.click("#lessons-button")
    page.click("#lessons-menu a[data-lesson='spindle-vs-roller']")
    explorer.wait_until("() => new URLSearchParams(location.search).get('step') === '1'")
    page.click("#lesson-choices button[data-choice='1']")
    page.click("#lesson-show")
    answer_shown(explorer)
    explorer.settle()
    page.fill("#ctl-process-pressure", "5")  # explored after the answer
    page.press("#ctl-process-pressure", "Enter")
    explorer.settle()
    page.click("#lesson-next")
    explorer.wait_until("() => new URLSearchParams(location.search).get('step') === '2'")
    page.click("#lesson-next")
    explorer.wait_until("() => new URLSearchParams(location.search).get('step') === '3'")
    explorer.settle()
    assert explorer.state()["process"]["pressure"] == pytest.approx(Params().process.pressure)

    page.go_back()
    explorer.wait_until("() => new URLSearchParams(location.search).get('step') === '2'")
    assert page.inner_text("#lesson-question") == lesson_text(spec["prediction"][1]["question"])
    assert page.locator("#lesson-answer").is_hidden() and page.is_disabled("#lesson-show")
    page.go_back()  # step 1, as it was left: the answer shown, the pressure explored
    explorer.wait_until("() => new URLSearchParams(location.search).get('step') === '1'")
    answer_shown(explorer)
    explorer.settle()
    assert explorer.state()["process"]["pressure"] == pytest.approx(5 * 6894.757293168361, rel=1e-9)
    assert page.get_attribute("#lesson-choices button[data-choice='1']", "aria-pressed") == "true"
    assert page.input_value("#ctl-process-pressure") == "5"
    page.go_back()  # out of the lesson: the explorer as it was
    explorer.wait_until("() => !new URLSearchParams(location.search).get('lesson')")
    explorer.settle()
    assert page.locator("#lesson-panel").is_hidden()
    assert explorer.state()["process"]["pressure"] == pytest.approx(27579.0291727)
    assert len(shown_plots(page)) == 10
    page.go_forward()
    explorer.wait_until("() => new URLSearchParams(location.search).get('step') === '1'")
    page.go_forward()
    explorer.wait_until("() => new URLSearchParams(location.search).get('step') === '2'")
    explorer.settle()
    assert page.inner_text("#lesson-question") == lesson_text(spec["prediction"][1]["question"])
    assert page.evaluate("document.getElementById('controls').inert")  # locked until the prediction
    page.reload()  # the same step again
    explorer.wait_updated(0)
    assert page.inner_text("#lesson-question") == lesson_text(spec["prediction"][1]["question"])
    page.problems.assert_none()


# ----------------------------------------------------------------------------- units
def test_lesson_quantities_and_numbers_follow_the_units_on_screen(explorer, page):
    spec = LESSONS["relative-velocity"]
    pr = spec["prediction"][0]
    explorer.open("lesson=relative-velocity")
    explorer.settle()
    # the question, its choices and the velocity plot all in ft/min and rpm
    assert page.inner_text("#lesson-question") == lesson_text(pr["question"]) == \
        "At 200 ft/min and 20 rpm, what is the slowest sliding speed anywhere on a 300 mm wafer?"
    choices = page.locator("#lesson-choices button").all_inner_texts()
    assert choices == [lesson_text(c) for c in pr["choices"]]
    assert "138.2 ft/min" in choices[1] and "m/s" not in " ".join(choices)
    assert "ft/min" in page.evaluate(COLORBAR)
    page.click(f"#lesson-choices button[data-choice='{pr['answer']}']")
    page.click("#lesson-show")
    answer_shown(explorer)
    model = evaluate(spec, 0)
    values = page.inner_text("#lesson-numbers .lesson-values")
    assert values == f"{model['after'] / FT_MIN:.4g} ft/min", values  # 138.2 ft/min, as the plot's colours
    assert "138.2 ft/min" in page.inner_text("#lesson-explanation")
    assert "(0.7018 m/s)" in page.inner_text("#lesson-numbers")
    # the units switch: every quantity in SI
    page.click("#units-si")
    explorer.wait_until("() => document.querySelector('#lesson-numbers .lesson-values')"
                        "?.textContent.endsWith('m/s')")
    assert page.inner_text("#lesson-question") == lesson_text(pr["question"], "si")
    assert "1.016 m/s" in page.inner_text("#lesson-question")
    assert "0.702 m/s" in page.inner_text("#lesson-explanation")
    assert page.inner_text("#lesson-numbers .lesson-values") == f"{model['after']:.4g} m/s"
    assert "m/s" in page.evaluate(COLORBAR)
    page.problems.assert_none()


@pytest.mark.parametrize("lesson_id", list(LESSONS))
def test_every_lessons_text_is_in_the_units_on_screen(explorer, page, lesson_id):
    spec = LESSONS[lesson_id]
    explorer.open(f"lesson={lesson_id}&units=si")
    for i, pr in enumerate(spec["prediction"]):
        if i:
            page.click("#lesson-next")
        explorer.wait_until("q => document.getElementById('lesson-question').textContent === q",
                            lesson_text(pr["question"], "si"))
        texts = page.locator("#lesson-choices button").all_inner_texts()
        assert texts == [lesson_text(c, "si") for c in pr["choices"]]
        for text in [page.inner_text("#lesson-question"), *texts]:
            for eng in ("ft/min", "rpm", "psi", " nm", "{{"):
                assert eng not in text, (lesson_id, i, text)
    page.problems.assert_none()


# ----------------------------------------------------------------------------- CSV in the units on screen
def test_csv_export_is_rounded_and_in_the_units_of_the_plot(explorer, page):
    explorer.open()
    with page.expect_download() as info:
        page.click("#card-velocity-field [data-export=csv]")
    rows = list(csv.reader(io.StringIO(open(info.value.path(), encoding="utf-8").read())))
    assert rows[0] == ["x [mm]", "y [mm]", "vx [ft/min]", "vy [ft/min]", "speed [ft/min]"]
    center = next(r for r in rows[1:] if float(r[0]) == 0 and float(r[1]) == 0)
    assert center[4] == "200.0"  # the wafer center slides at the pad speed
    assert all(significant(x) <= 10 for r in rows[1:] for x in r)
    page.click("#units-si")
    with page.expect_download() as info:
        page.click("#card-stribeck [data-export=csv]")
    rows = list(csv.reader(io.StringIO(open(info.value.path(), encoding="utf-8").read())))
    assert rows[0] == ["speed [m/s]", "g [1]", "h [1]", "linear [1]"]
    assert len(rows) > 100
    assert all(significant(x) <= 10 for r in rows[1:] for x in r)
    assert all(float(x) > 0 for r in rows[1:] for x in r)
    page.problems.assert_none()


# ----------------------------------------------------------------------------- the address
def test_the_address_holds_only_values_shown_and_never_an_invalid_one(explorer, page):
    explorer.open()

    def url_values() -> dict:
        return {k: v for k, v in query(page).items() if "." in k and k.split(".")[0] != "sim"}

    # slider steps in the engineering units and in SI: the address holds the value on screen
    for system in ("eng", "si"):
        page.click(f"#units-{system}")
        for path in ("process.pressure", "process.pad_speed", "process.carrier_speed",
                     "conditioner.sweep_period"):
            page.locator(f"#slider-{path.replace('.', '-')}").focus()
            for _ in range(3):
                page.keyboard.press("ArrowRight")
            explorer.settle()
            text = url_values()[path]
            assert significant(text) <= 12, (path, text)
            shown = float(page.input_value(f"#ctl-{path.replace('.', '-')}"))
            spec = page.evaluate("p => window.cmpExplorer.state.unitOf(p)", path)
            assert units.from_si(float(text), spec) == pytest.approx(shown, rel=1e-9), (path, text, shown)
    # a typed value with float noise: the address holds the value, not the noise
    page.fill("#ctl-process-pressure", str(0.1 + 0.2 + 20000))  # 20000.300000000003 Pa
    page.press("#ctl-process-pressure", "Enter")
    explorer.settle()
    assert url_values()["process.pressure"] == "20000.3"
    # invalid entries never reach the address: out of range, not a number, in SI and engineering units
    good = dict(url_values())
    for system, path, bad in (("si", "process.pad_speed", "-3"), ("si", "wafer.radius", "1e999"),
                              ("eng", "process.carrier_speed", "1e9"),
                              ("eng", "conditioner.sweep_period", "-1")):
        page.click(f"#units-{system}")
        ctl = f"#ctl-{path.replace('.', '-')}"
        if page.locator(ctl).is_hidden():
            page.evaluate("p => document.querySelector(`[data-path='${p}']`).closest('details')"
                          ".open = true", path)
        page.fill(ctl, bad)
        page.press(ctl, "Enter")
        explorer.wait_until("p => document.getElementById('err-' + p.replace('.', '-'))"
                            ".textContent !== ''", path)
        page.wait_for_timeout(200)
        assert url_values().get(path) == good.get(path), (path, bad, url_values())
        assert bad not in page.url
        page.fill(ctl, page.evaluate("p => { const s = window.cmpExplorer.state; const u = s.unitOf(p);"
                                     " return String(s.get(p) / window.cmpExplorer.app.units.factor(u)); }",
                                     path))
        page.press(ctl, "Enter")
        explorer.settle()
