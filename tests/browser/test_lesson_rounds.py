"""Browser tests of the lessons that ask: a predict-change-reveal round, progress kept in the
address, a teacher's lessons file (environment variable and upload), a bad file refused."""

import textwrap

import pytest

from conftest import Page, start_server, stop_server

pytestmark = pytest.mark.browser

COURSE = textwrap.dedent("""\
    title: Coupling course
    lessons:
      - id: damping
        preset: default
        title: Damping the coupling
        text: The default drive with a damped coupling.
        focus: Da
        params: {C_s: 200}
        notes: Ask what a coupling damper is for.
        task:
          question: Take the damping out. Does the largest K_d rise?
          measure: {kind: peak, signal: Kd}
          change: {params: {C_s: 0}, by: button}
          predict:
            kind: direction
            tolerance: 0.001
            choices: {higher: It rises, lower: It falls, same: It stays}
    """)


def open_lessons(pg):
    pg.page.get_by_text("Lessons", exact=True).first.click()
    pg.page.get_by_role("button", name="Start", exact=True).first.wait_for(timeout=20_000)


def lesson_select(pg, label_start):
    sel = pg.page.locator(".gc-lessons select").first
    value = [o for o in sel.locator("option").all_text_contents() if o.startswith(label_start)][0]
    sel.select_option(label=value)


def test_a_lessons_predict_change_reveal_round_and_progress_in_the_address(open_page):
    import gearcore
    from gearcore.studies.paper import tooth_spread

    pg = open_page()
    open_lessons(pg)
    lesson_select(pg, "Fig. 12")
    pg.wait_text("gc-lessons-text", "Lesson 8 of 13: Fig. 12", timeout=20_000)
    # the three r side by side, drawn from the parameters
    pg.wait("gc.src('lesson-er-2') !== null", timeout=20_000)
    assert pg.js("gc.src('lesson-er-0').title.text") == "E_r, r = 0.1"
    assert pg.wait_text("gc-lesson-task", "Predict:", timeout=20_000).startswith("Predict:")
    reveal = pg.page.locator(".gc-lesson-reveal button")
    assert reveal.is_disabled()
    pg.page.locator(".gc-lesson-predict").get_by_text("It grows").click()
    apply = pg.page.locator(".gc-lesson-apply button")
    pg.page.wait_for_function("(b) => !b.disabled", arg=apply.element_handle(), timeout=30_000)
    before = pg.fingerprint("Ad")
    apply.click()
    pg.wait_changed(before, "Ad", timeout=30_000)  # the change's run (r = 1) is drawn
    pg.page.wait_for_function("(b) => !b.disabled", arg=reveal.element_handle(), timeout=30_000)
    reveal.click()
    text = pg.wait_text("gc-lesson-answer", "Your prediction held.", timeout=20_000)
    # the numbers shown are the spread measured here from the same runs
    want = [tooth_spread(gearcore.simulate(gearcore.preset("fig12", r=r), "steady"), "Ad")
            for r in (0.3, 1.0)]
    assert f"{want[0]:.3f} before the change" in text and f"{want[1]:.3f} after it" in text
    assert "tasks done: 1 of 8" in pg.text("gc-lessons-progress")
    pg.page.wait_for_function("() => location.search.includes('done=fig12') && "
                              "location.search.includes('lesson=fig12')", timeout=15_000)
    pg.page.reload()
    pg.wait("gc.ready()", timeout=60_000)
    pg.wait_text("gc-lessons-progress", "tasks done: 1 of 8", timeout=20_000)
    assert "Lesson 8 of 13: Fig. 12" in pg.text("gc-lessons-text")
    assert "r=1" in pg.js("location.search")  # the changed run's parameters too


def test_fig13_pins_the_healthy_gear_by_itself(open_page):
    pg = open_page()
    open_lessons(pg)
    lesson_select(pg, "Fig. 13")
    pg.wait_text("gc-lessons-text", "Lesson 9 of 13: Fig. 13", timeout=20_000)
    # one choice, no clicks on Pin: the healthy run appears as the reference
    pg.page.wait_for_function("() => location.search.includes('ref.A=80')", timeout=60_000)
    assert "healthy gear" in pg.text("gc-lessons-text")


def upload(pg, name, data):
    pg.page.locator(".gc-lessons-load input[type=file]").wait_for(state="attached", timeout=20_000)
    pg.page.locator(".gc-lessons-load input[type=file]").set_input_files(
        files=[{"name": name, "mimeType": "application/x-yaml", "buffer": data}])


def test_a_teachers_file_uploaded_and_a_bad_one_refused_with_its_line(open_page):
    pg = open_page()
    open_lessons(pg)
    pg.page.get_by_text("Teachers: your own lessons").first.click()  # open the card
    bad = COURSE.replace("focus: Da", "focus: Dx").encode()
    upload(pg, "<i>course</i>.yaml", bad)
    text = pg.wait_text("gc-lessons-file", "was refused", timeout=30_000)
    assert "<i>course</i>.yaml was refused" in text  # the name as text, not markup
    line = COURSE.splitlines().index("    focus: Da") + 1
    assert f"line {line}: focus = 'Dx' is not allowed" in text
    assert "13 lessons" in pg.text("gc-lessons-progress")  # nothing changed
    upload(pg, "course.yaml", COURSE.encode())
    pg.wait_text("gc-lessons-file", "course.yaml: 1 lessons, 1 with a task", timeout=30_000)
    pg.wait_text("gc-lessons-text", "Coupling course", timeout=20_000)
    pg.page.get_by_role("button", name="Start", exact=True).first.click()
    try:
        pg.wait_text("gc-lessons-text", "Lesson 1 of 1: Damping the coupling", timeout=30_000)
    except Exception:
        pg.page.screenshot(path="/tmp/up.png")
        print("SHOWN:", pg.text("gc-lessons-text"))
        raise
    assert "Ask what a coupling damper" not in pg.text("gc-lessons-text")
    pg.page.locator(".gc-lesson-teacher input").check()
    pg.wait_text("gc-lessons-text", "Ask what a coupling damper is for.", timeout=10_000)


def _start(folder, **env_extra):
    """The shared start (conftest.start_server) with a longer first answer allowed."""
    return start_server(folder, env_extra, first_answer_s=300, try_s=150)


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """This module's own server (the built-in lessons); see `_start`."""
    srv, fh = _start(tmp_path_factory.mktemp("lessons"))
    yield srv
    stop_server(srv, fh)


@pytest.fixture(scope="module")
def course_server(tmp_path_factory):
    """A server whose lessons come from a teacher's file (GEARCORE_LESSONS)."""
    folder = tmp_path_factory.mktemp("course")
    (folder / "course.yaml").write_text(COURSE)
    srv, fh = _start(folder, GEARCORE_LESSONS=str(folder / "course.yaml"))
    yield srv
    stop_server(srv, fh)


def test_a_teachers_file_from_the_environment_and_its_round(browser, course_server):
    import gearcore

    ctx = browser.new_context(viewport={"width": 1500, "height": 1000})
    try:
        pg = Page(ctx, course_server.url)
        open_lessons(pg)
        assert "Coupling course" in pg.text("gc-lessons-text")
        pg.page.get_by_role("button", name="Start", exact=True).first.click()
        pg.wait_text("gc-lessons-text", "Lesson 1 of 1: Damping the coupling", timeout=20_000)
        pg.page.locator(".gc-lesson-predict").get_by_text("It rises").click()
        apply = pg.page.locator(".gc-lesson-apply button")
        pg.page.wait_for_function("(b) => !b.disabled", arg=apply.element_handle(), timeout=30_000)
        apply.click()
        reveal = pg.page.locator(".gc-lesson-reveal button")
        pg.page.wait_for_function("(b) => !b.disabled", arg=reveal.element_handle(), timeout=30_000)
        reveal.click()
        text = pg.wait_text("gc-lesson-answer", "before the change", timeout=20_000)
        peaks = [float(gearcore.simulate(scenario="steady", C_s=c).Kd.max()) for c in (200.0, 0.0)]
        assert f"{peaks[0]:.3f} before the change" in text and f"{peaks[1]:.3f} after it" in text
        held = peaks[1] - peaks[0] > 0.001
        assert ("Your prediction held." if held else "did not hold") in text
        assert not pg.errors, pg.errors
    finally:
        ctx.close()
