"""Guided lessons in real headless Chromium: each lesson from its URL, a prediction answered, leaving.

What a lesson sets comes from its file (parsed here); the model's numbers the page shows are
compared with :func:`app.lessons.evaluate` and :func:`cmpmodel.steady_torques` run in the test.
Screenshots go to ``test-artifacts/``.
"""

from __future__ import annotations

import math
from urllib.parse import parse_qs, urlparse

import pytest
from cmp_explorer.lessons import evaluate, load_lessons
from conftest import ExplorerPage, lesson_text

from cmpmodel import PARAMETERS, Params, steady_torques, units

LESSONS = load_lessons()
SPECS = {s.path: s for s in PARAMETERS}
DEFAULTS = Params().to_dict()


def lesson(lesson_id: str) -> dict:
    return next(x for x in LESSONS if x["id"] == lesson_id)


def flat(d: dict) -> dict:
    return {f"{g}.{k}": v for g, values in d.items() for k, v in values.items()}


def query(page) -> dict:
    return {k: v[0] for k, v in parse_qs(urlparse(page.evaluate("location.href")).query).items()}


def visible_plots(page) -> list[str]:
    return page.evaluate("[...document.querySelectorAll('#plots .card[data-plot]')]"
                         ".filter(c => c.offsetParent !== null).map(c => c.dataset.plot)")


def assert_params(got: dict, want: dict) -> None:
    for path, v in flat(want).items():
        g, k = path.split(".")
        if isinstance(v, float):
            assert got[g][k] == pytest.approx(v, rel=1e-12, abs=1e-300), path
        else:
            assert got[g][k] == v, path


def control_shows(page, path: str, value) -> None:
    """The control of ``path`` shows ``value`` (SI) in the unit on screen (engineering units)."""
    spec = SPECS[path]
    ctl = page.locator(f"#ctl-{path.replace('.', '-')}")
    if spec.type == "bool":
        assert ctl.is_checked() == value, path
    elif spec.type == "choice":
        assert ctl.input_value() == value, path
    else:
        shown = float(ctl.input_value())
        assert shown == pytest.approx(units.from_si(value, spec.display_unit), rel=1e-4, abs=1e-9), path


@pytest.mark.parametrize("lesson_id", [x["id"] for x in LESSONS])
def test_every_lesson_opens_from_its_url_and_sets_what_it_says(explorer: ExplorerPage, page, lesson_id,
                                                               artifacts_dir):
    spec = lesson(lesson_id)
    explorer.open(f"lesson={lesson_id}")
    last = explorer.settle()
    assert last["ok"], last
    want = Params.from_dict(spec.get("params", {})).to_dict()
    assert_params(explorer.state(), want)
    q = query(page)
    assert q["lesson"] == lesson_id and q["step"] == "1"
    for path, v in flat(spec.get("params", {})).items():  # in the URL when not the default
        if v != flat(DEFAULTS)[path]:
            got = q[path]
            if isinstance(v, bool):
                assert got == str(v).lower(), path
            elif isinstance(v, float):
                assert float(got) == pytest.approx(v, rel=1e-11), path
            else:
                assert got == str(v), path
        control_shows(page, path, v)
    # exactly its plots, in its order, each drawn and marked; the 3D view iff the lesson asks
    assert visible_plots(page) == spec["plots"]
    assert set(last["plots"]) <= set(spec["plots"])  # the others are not even computed
    for pid in spec["plots"]:
        assert page.evaluate("id => document.getElementById('plot-' + id)._fullData.length", pid) > 0
        assert "lesson-focus" in page.get_attribute(f"#card-{pid}", "class")
    assert page.locator("#scene-3d").is_visible() == spec.get("scene", False)
    # the panel: title, what to look at, the first question with its choices as buttons
    panel = page.locator("#lesson-panel")
    assert panel.is_visible()
    assert page.inner_text("#lesson-title") == spec["title"]
    assert page.inner_text("#lesson-look").split() == lesson_text(spec["look"]).split()
    first = spec["prediction"][0]  # quantities in the units on screen (lesson_text)
    assert page.inner_text("#lesson-question") == lesson_text(first["question"])
    choices = page.locator("#lesson-choices button").all_inner_texts()
    assert choices == [lesson_text(c) for c in first["choices"]]
    assert page.is_disabled("#lesson-show")  # predict first
    assert page.evaluate("document.getElementById('controls').inert")  # the sliders wait
    page.screenshot(path=str(artifacts_dir / f"lesson-{lesson_id}-1366x768.png"))
    page.problems.assert_none()


def shown_numbers(page) -> tuple[float, float]:
    box = page.locator("#lesson-numbers")
    return float(box.get_attribute("data-before")), float(box.get_attribute("data-after"))


def test_predict_then_show_me_applies_the_change_and_shows_the_models_numbers(explorer, page, artifacts_dir):
    lesson_id = "spindle-vs-roller"
    spec = lesson(lesson_id)
    base = Params.from_dict(spec.get("params", {}))
    explorer.open(f"lesson={lesson_id}")
    explorer.settle()
    assert explorer.readout("drive") == pytest.approx(steady_torques(base).roller_torque, rel=1e-9)

    # prediction 1 by keyboard: focus the right choice, press it, then "Show me"
    pr = spec["prediction"][0]
    right = f"#lesson-choices button[data-choice='{pr['answer']}']"
    page.focus(right)
    page.keyboard.press("Enter")
    assert page.get_attribute(right, "aria-pressed") == "true"
    page.focus("#lesson-show")
    page.keyboard.press("Enter")
    explorer.settle()
    after = base.updated(pr["try"])
    assert_params(explorer.state(), after.to_dict())
    assert explorer.readout("drive") == pytest.approx(steady_torques(after).roller_torque, rel=1e-9)
    assert explorer.readout("spindle") == pytest.approx(steady_torques(after).spindle_torque, rel=1e-9)
    explorer.wait_until("() => document.getElementById('lesson-numbers').dataset.after !== undefined")
    model = evaluate(spec, 0)
    before_shown, after_shown = shown_numbers(page)
    assert before_shown == pytest.approx(model["before"], rel=1e-12)
    assert after_shown == pytest.approx(model["after"], rel=1e-12)
    text = page.inner_text("#lesson-numbers")
    assert "→" in text and "N·m" in text
    assert page.locator("#lesson-verdict").get_attribute("class").split()[-1] == "right"
    assert page.inner_text("#lesson-explanation").split() == lesson_text(pr["explanation"]).split()
    assert page.inner_text("#lesson-equation") == pr["equation"]
    assert not page.evaluate("document.getElementById('controls').inert")  # now explore
    q = query(page)
    assert (q["step"], q["pick"]) == ("1", str(pr["answer"] + 1))
    assert float(q["process.pad_speed"]) == pytest.approx(after.process.pad_speed, rel=1e-11)
    page.screenshot(path=str(artifacts_dir / "lesson-answer-1366x768.png"))

    # next prediction: back to the lesson's own parameters; a wrong pick is called wrong
    page.click("#lesson-next")
    explorer.settle()
    assert_params(explorer.state(), base.to_dict())
    pr = spec["prediction"][1]
    wrong = (pr["answer"] + 1) % len(pr["choices"])
    page.click(f"#lesson-choices button[data-choice='{wrong}']")
    page.click("#lesson-show")
    explorer.settle()
    explorer.wait_until("() => document.getElementById('lesson-numbers').dataset.after !== undefined")
    model = evaluate(spec, 1)
    assert shown_numbers(page) == pytest.approx((model["before"], model["after"]), rel=1e-12)
    assert model["after"] == pytest.approx(steady_torques(base.updated(pr["try"])).spindle_torque, rel=1e-9)
    assert page.locator("#lesson-verdict").get_attribute("class").split()[-1] == "wrong"
    assert "correct" in page.get_attribute(f"#lesson-choices button[data-choice='{pr['answer']}']", "class")

    # reload: the same lesson, step and revealed answer
    page.reload()
    explorer.wait_updated(0)
    explorer.settle()
    explorer.wait_until("() => document.getElementById('lesson-numbers').dataset.after !== undefined")
    assert page.inner_text("#lesson-question") == lesson_text(pr["question"])
    assert shown_numbers(page) == pytest.approx((model["before"], model["after"]), rel=1e-12)
    assert_params(explorer.state(), base.updated(pr["try"]).to_dict())
    page.problems.assert_none()


def test_lessons_menu_next_lesson_and_leaving_restore_the_explorer(explorer, page):
    explorer.open("process.pressure=27579.0291727")  # 4 psi: what the explorer showed before the lesson
    before = explorer.state()
    all_plots = visible_plots(page)
    assert len(all_plots) == 8 + 2  # the eight plots, then the sensitivity and the sweep card
    assert all_plots[8:] == ["sensitivity", "sweep"]
    page.click("#lessons-button")
    items = page.locator("#lessons-menu a")
    assert items.count() == len(LESSONS)
    page.keyboard.press("ArrowDown")  # the menu is keyboard driven
    page.keyboard.press("Enter")
    second = LESSONS[1]
    explorer.wait_until("id => new URLSearchParams(location.search).get('lesson') === id", second["id"])
    explorer.settle()
    assert visible_plots(page) == second["plots"]
    assert_params(explorer.state(), Params.from_dict(second.get("params", {})).to_dict())
    # the last prediction's "Next" goes on to the next lesson
    for _ in range(len(second["prediction"])):
        page.click("#lesson-next")
    third = LESSONS[2]
    explorer.wait_until("id => new URLSearchParams(location.search).get('lesson') === id", third["id"])
    explorer.settle()
    assert visible_plots(page) == third["plots"]
    assert page.locator("#scene-3d").is_visible() == third.get("scene", False)
    page.click("#lesson-leave")
    explorer.settle()
    assert visible_plots(page) == all_plots
    assert page.locator("#scene-3d").is_visible()
    assert page.locator("#lesson-panel").is_hidden()
    assert "lesson" not in query(page)
    assert not page.evaluate("document.getElementById('controls').inert")
    got = explorer.state()
    for path, v in flat(before).items():
        g, k = path.split(".")
        assert got[g][k] == v or (isinstance(v, float) and math.isclose(got[g][k], v, rel_tol=1e-12)), path
    for pid in all_plots[:9]:  # every plot drawn again for the restored settings (a sweep waits to be asked)
        assert page.evaluate("id => document.getElementById('plot-' + id)._fullData.length", pid) > 0
    page.problems.assert_none()


def test_lesson_is_readable_on_a_projector(explorer, page, artifacts_dir):
    page.set_viewport_size({"width": 1920, "height": 1080})
    explorer.open("lesson=conditioning&step=2")
    explorer.settle()
    assert page.inner_text("#lesson-step").startswith("Prediction 2 of")
    size = page.evaluate("({w: document.documentElement.scrollWidth, vw: innerWidth, font: parseFloat("
                         "getComputedStyle(document.getElementById('lesson-panel')).fontSize)})")
    assert size["w"] <= size["vw"]
    assert size["font"] >= 16
    for pid in lesson("conditioning")["plots"]:
        box = page.locator(f"#plot-{pid}").bounding_box()
        assert box["width"] >= 450 and box["height"] >= 300, (pid, box)
    page.screenshot(path=str(artifacts_dir / "lesson-conditioning-1920x1080.png"))
    page.problems.assert_none()
