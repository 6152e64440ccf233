"""Tests of dhkin.viewer: the self-contained HTML page and its JavaScript kinematics (issue 7).

Three layers: the HTML as text (sliders, embedded model, no network); the page's
forward kinematics run in Node where it is installed; and the page itself in
headless Chromium (Debian's ``chromium`` and ``chromium-driver``, driven by
Selenium), skipped with a message where those are missing.
"""

from __future__ import annotations

import html.parser
import json
import os
import re
import shutil
import subprocess
import tempfile
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import dhkin
from dhkin import DHKinError, Robot
from dhkin.geometry import home, joint_ranges
from dhkin.transforms import rot_x, rot_z, translation, zyz_from_rotation
from dhkin.viewer import to_html, write_html

TOL = 1e-9


def _random_frame(rng: np.random.Generator) -> np.ndarray:
    """A random rigid transform built from elementary rotations and a translation."""
    angles = rng.uniform(-np.pi, np.pi, size=3)
    rotation = rot_z(angles[0]) @ rot_x(angles[1]) @ rot_z(angles[2])
    return translation(rng.uniform(-0.5, 0.5, size=3)) @ rotation


def _robots() -> dict[str, Robot]:
    """Robots covering both conventions, prismatic joints, offsets, limits, base and tool."""
    rng = np.random.default_rng(7)
    robots = {
        "planar": Robot.from_table([(1.0, 0, 0, 0), (0.8, 0, 0, 0)], name="planar elbow"),
        "stanford": Robot.from_table(
            [(0, -np.pi / 2, 0.4, 0), (0, np.pi / 2, 0.15, 0), (0, 0, 0.3, 0),
             (0, -np.pi / 2, 0, 0), (0, np.pi / 2, 0, 0), (0, 0, 0.1, 0)],
            joints="RRPRRR", qlim=[None, (-2, 2), (0.1, 0.8), None, None, None],
            name="stanford-like",
        ),
        "scara-modified": Robot.from_table(
            [(0, 0, 0.3, 0.2), (0.4, 0, 0, -0.3), (0.3, np.pi, 0.05, 0), (0, 0, 0.1, 0.4)],
            joints="RRPR", convention="modified", base=_random_frame(rng),
            tool=_random_frame(rng), name="scara </script> & <b>",
        ),
        "twisted": Robot.from_table(
            [(0.2, 0.7, 0.1, 0.3), (0.3, -1.1, 0.2, 0.5), (0.1, 0.4, 0.25, -0.2)],
            joints="RPR", convention="standard", tool=_random_frame(rng),
        ),
    }
    try:
        from dhkin import models

        for name in models.names():
            robots[f"model-{name}"] = models.get(name)
    except (ImportError, AttributeError):  # the built-in models are not there yet
        pass
    return robots


ROBOTS = _robots()


class _Inputs(html.parser.HTMLParser):
    """Collects the attributes of every <input> and every src/href of a page."""

    def __init__(self) -> None:
        super().__init__()
        self.inputs: list[dict[str, str | None]] = []
        self.links: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        attributes = dict(attrs)
        if tag == "input":
            self.inputs.append(attributes)
        for key in ("src", "href"):
            if attributes.get(key):
                self.links.append(str(attributes[key]))


def _embedded_model(page: str) -> dict:
    pattern = r'<script id="dhkin-model" type="application/json">(.*?)</script>'
    match = re.search(pattern, page, re.S)
    assert match is not None
    return json.loads(match.group(1))


# --------------------------------------------------------------------------- the page as text


@pytest.mark.parametrize("key", sorted(ROBOTS))
def test_page_has_one_slider_per_joint_within_its_range(key: str) -> None:
    """Issue 7: one <input type="range" data-joint="i"> per joint, i from 1, inside its range."""
    robot = ROBOTS[key]
    parser = _Inputs()
    parser.feed(to_html(robot))
    sliders = [a for a in parser.inputs if a.get("type") == "range"]
    assert [a["data-joint"] for a in sliders] == [str(i) for i in range(1, robot.n + 1)]
    ranges = joint_ranges(robot)
    for i, slider in enumerate(sliders):
        assert float(slider["min"]) == ranges[0, i]
        assert float(slider["max"]) == ranges[1, i]
        assert ranges[0, i] <= float(slider["value"]) <= ranges[1, i]


def test_page_embeds_the_robot_table_exactly() -> None:
    """The JSON in the page round-trips the table, base, tool and kinds bit for bit."""
    robot = ROBOTS["scara-modified"]
    model = _embedded_model(to_html(robot, q=[0.1, 0.2, 0.05, 0.3]))
    assert model["kinds"] == robot.kinds
    assert model["convention"] == "modified"
    assert np.array_equal(np.array(model["table"]), robot.table)
    assert np.array_equal(np.array(model["base"]).reshape(4, 4), robot.base)
    assert np.array_equal(np.array(model["tool"]).reshape(4, 4), robot.tool)
    assert model["q"] == [0.1, 0.2, 0.05, 0.3]


def test_page_needs_no_network_and_escapes_names(tmp_path: Path) -> None:
    """The page loads nothing from outside (no src/href, no URL in scripts) and escapes the name."""
    robot = ROBOTS["scara-modified"]
    page = write_html(robot, tmp_path / "arm.html").read_text(encoding="utf-8")
    parser = _Inputs()
    parser.feed(page)
    assert parser.links == []
    assert "http://" not in page
    assert "https://" not in page
    assert "<b>" not in page  # the robot's name is escaped in HTML and in the JSON
    assert page.count("</script>") == page.count("<script")
    assert _embedded_model(page)["name"] == robot.name


def test_write_html_returns_the_path_and_matches_to_html(tmp_path: Path) -> None:
    """write_html writes exactly to_html's page and returns the path."""
    robot = ROBOTS["planar"]
    path = write_html(robot, str(tmp_path / "planar.html"), q=[0.1, 0.2], title="two links")
    assert path == tmp_path / "planar.html"
    assert path.read_text(encoding="utf-8") == to_html(robot, q=[0.1, 0.2], title="two links")
    assert "<title>dhkin: two links</title>" in path.read_text(encoding="utf-8")


def test_bad_q_raises() -> None:
    """A q of the wrong length, a batch or a NaN raises a DHKinError naming q."""
    robot = ROBOTS["planar"]
    with pytest.raises(DHKinError, match=r"`q` must have shape \(\.\.\., 2\)"):
        to_html(robot, q=[0.1, 0.2, 0.3])
    with pytest.raises(DHKinError, match="one configuration"):
        to_html(robot, q=[[0.1, 0.2], [0.3, 0.4]])
    with pytest.raises(DHKinError, match="must be finite"):
        to_html(robot, q=[0.1, np.nan])
    with pytest.raises(TypeError, match=r"dhkin\.Robot"):
        to_html("planar")  # type: ignore[arg-type]


def test_initial_q_outside_the_default_range_widens_the_slider() -> None:
    """A q beyond [−π, π] on an unlimited joint extends that slider to include it."""
    robot = ROBOTS["planar"]
    model = _embedded_model(to_html(robot, q=[4.0, -5.0]))
    assert model["ranges"][0] == [-np.pi, 4.0]
    assert model["ranges"][1] == [-5.0, np.pi]


def test_viewer_is_reached_lazily_from_dhkin() -> None:
    """dhkin.viewer.write_html is reachable after a plain import dhkin."""
    assert dhkin.viewer.write_html is write_html


# --------------------------------------------------------------------------- JavaScript FK in Node

NODE = shutil.which("node")


def _node_samples(robot: Robot) -> np.ndarray:
    ranges = joint_ranges(robot)
    return np.random.default_rng(11).uniform(ranges[0], ranges[1], size=(50, robot.n))


@pytest.fixture(scope="module")
def node_results(tmp_path_factory: pytest.TempPathFactory) -> dict[str, list[dict]]:
    """kinematics.js evaluated in one Node process for every robot's sample configurations."""
    if NODE is None:
        pytest.skip("Node.js is not installed (the browser tests cover the page's FK)")
    script = resources.files("dhkin").joinpath("data", "kinematics.js")
    jobs = {key: {"model": _embedded_model(to_html(robot)), "q": _node_samples(robot).tolist()}
            for key, robot in ROBOTS.items()}
    program = tmp_path_factory.mktemp("node") / "run.js"
    program.write_text(
        f"const K = require({json.dumps(str(script))});\n"
        f"const jobs = {json.dumps(jobs)};\n"
        "const out = {};\n"
        "for (const [key, job] of Object.entries(jobs)) {\n"
        "  const model = K.prepare(job.model);\n"
        "  out[key] = job.q.map((q) => { const r = K.forward(model, q);"
        " return { tool: r.tool, frames: r.frames, zyz: K.zyz(r.tool) }; });\n"
        "}\n"
        "process.stdout.write(JSON.stringify(out));\n",
        encoding="utf-8",
    )
    completed = subprocess.run(
        [NODE, str(program)], check=True, capture_output=True, text=True, timeout=120
    )
    return json.loads(completed.stdout)


@pytest.mark.parametrize("key", sorted(ROBOTS))
def test_javascript_fk_equals_robot_fk(node_results: dict[str, list[dict]], key: str) -> None:
    """kinematics.js computes robot.fk, robot.fk_all and ZYZ angles to 1e-9 over random q."""
    robot = ROBOTS[key]
    q = _node_samples(robot)
    output = node_results[key]
    tool = np.array([entry["tool"] for entry in output]).reshape(-1, 4, 4)
    frames = np.array([entry["frames"] for entry in output]).reshape(-1, robot.n + 1, 4, 4)
    assert_allclose(tool, robot.fk(q), atol=TOL)
    assert_allclose(frames, robot.fk_all(q), atol=TOL)
    zyz = np.array([entry["zyz"] for entry in output])
    assert_allclose(zyz, zyz_from_rotation(robot.fk(q)[:, :3, :3]).angles[:, 0], atol=1e-8)


# --------------------------------------------------------------------------- the page in Chromium


def _chromium() -> tuple[str, str] | None:
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    return (browser, driver) if browser and driver else None


@pytest.fixture(scope="module")
def browser():
    """Headless Debian Chromium through Selenium, with the browser console captured."""
    paths = _chromium()
    # CI sets DHKIN_REQUIRE_BROWSER=1 so that a missing browser fails instead of skipping
    missing = pytest.fail if os.environ.get("DHKIN_REQUIRE_BROWSER") == "1" else pytest.skip
    if paths is None:
        missing(
            "headless Chromium not found: the viewer's browser test needs "
            "`apt-get install chromium chromium-driver` (Debian) and `pip install selenium`"
        )
    try:
        from selenium import webdriver
    except ImportError:
        missing("the viewer's browser test needs `pip install selenium` (dhkin[test])")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = paths[0]
    for flag in (
        "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--disable-dev-shm-usage", "--window-size=1280,800",
    ):
        options.add_argument(flag)
    profile = tempfile.TemporaryDirectory()
    options.add_argument(f"--user-data-dir={profile.name}")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(paths[1]), options=options)
    try:
        yield driver
    finally:
        driver.quit()
        profile.cleanup()


def _open(driver, robot: Robot, folder: Path, q: np.ndarray | None = None) -> None:
    path = write_html(robot, folder / "arm.html", q=q)
    driver.get(path.as_uri())
    driver.get_log("browser")  # start each page with an empty console record


def _console_errors(driver) -> list[dict]:
    return [entry for entry in driver.get_log("browser") if entry["level"] in ("SEVERE", "ERROR")]


_READ_DISPLAY = """
const value = (selector) => Number(document.querySelector(selector).getAttribute("data-value"));
const pose = [];
for (let r = 0; r < 4; r++) {
  for (let c = 0; c < 4; c++) {
    pose.push(value(`#dhkin-pose td[data-row="${r}"][data-col="${c}"]`));
  }
}
return {
  pose: pose,
  text: Array.from(document.querySelectorAll("#dhkin-pose td")).map((td) => Number(td.textContent)),
  position: ["x", "y", "z"].map((name) => value(`#dhkin-position [data-name="${name}"]`)),
  zyz: ["phi", "theta", "psi"].map((name) => value(`#dhkin-zyz [data-name="${name}"]`)),
};
"""


def _displayed(driver) -> dict[str, np.ndarray]:
    """The numbers the page shows: its 4×4 pose, position and ZYZ angles, read from the DOM."""
    shown = driver.execute_script(_READ_DISPLAY)
    return {
        "pose": np.array(shown["pose"]).reshape(4, 4),
        "text": np.array(shown["text"]).reshape(4, 4),
        "position": np.array(shown["position"]),
        "zyz": np.array(shown["zyz"]),
    }


@pytest.mark.parametrize("key", ["stanford", "scara-modified"])
def test_browser_slider_moves_the_displayed_pose_to_fk(browser, key: str, tmp_path: Path) -> None:
    """Moving a slider by keyboard changes q; the displayed pose equals robot.fk(q) to 1e-9."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    robot = ROBOTS[key]
    q0 = 0.5 * (joint_ranges(robot)[0] + joint_ranges(robot)[1]) + 0.1
    _open(browser, robot, tmp_path, q0)
    assert_allclose(_displayed(browser)["pose"], robot.fk(q0), atol=TOL)

    slider = browser.find_element(By.CSS_SELECTOR, 'input[type="range"][data-joint="2"]')
    slider.send_keys(Keys.ARROW_RIGHT * 25)
    q = np.array(browser.execute_script("return window.dhkin.getJoints();"))
    assert q[1] == pytest.approx(float(slider.get_attribute("value")), abs=1e-12)
    assert abs(q[1] - q0[1]) > 1e-3  # the slider really moved joint 2
    assert_allclose(np.delete(q, 1), np.delete(q0, 1), atol=0)

    expected = robot.fk(q)
    shown = _displayed(browser)
    assert_allclose(shown["pose"], expected, atol=TOL)
    assert_allclose(shown["text"], expected, atol=0.5e-4 + 1e-12)  # what a reader sees: 4 decimals
    pose = np.array(browser.execute_script("return window.dhkin.getPose();")).reshape(4, 4)
    assert_allclose(pose, expected, atol=TOL)
    assert_allclose(shown["position"], expected[:3, 3], atol=TOL)
    assert_allclose(shown["zyz"], zyz_from_rotation(expected[:3, :3]).angles[0], atol=1e-8)
    assert _console_errors(browser) == []


@pytest.mark.parametrize("key", sorted(ROBOTS))
def test_browser_set_joints_matches_fk(browser, key: str, tmp_path: Path) -> None:
    """window.dhkin.setJoints(q) then getPose() and getFrames() equal fk and fk_all for random q."""
    robot = ROBOTS[key]
    rng = np.random.default_rng(3)
    ranges = joint_ranges(robot)
    _open(browser, robot, tmp_path)
    assert len(browser.find_elements("css selector", 'input[type="range"][data-joint]')) == robot.n
    q = rng.uniform(ranges[0], ranges[1], size=(4, robot.n))
    results = browser.execute_script(
        "return arguments[0].map((q) => { window.dhkin.setJoints(q);"
        " return [window.dhkin.getJoints(), window.dhkin.getPose(), window.dhkin.getFrames()]; });",
        q.tolist(),
    )
    assert [joints for joints, _, _ in results] == q.tolist()
    poses = np.array([pose for _, pose, _ in results]).reshape(-1, 4, 4)
    assert_allclose(poses, robot.fk(q), atol=TOL)
    frames = np.array([frames for _, _, frames in results]).reshape(-1, robot.n + 1, 4, 4)
    assert_allclose(frames, robot.fk_all(q), atol=TOL)
    assert_allclose(_displayed(browser)["pose"], robot.fk(q[-1]), atol=TOL)
    assert _console_errors(browser) == []


def test_browser_orbit_zoom_and_bad_set_joints(browser, tmp_path: Path) -> None:
    """Dragging, scrolling and toggling frames raise no console error; a bad setJoints throws."""
    from selenium.common.exceptions import JavascriptException
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.actions.wheel_input import ScrollOrigin
    from selenium.webdriver.common.by import By

    robot = ROBOTS["stanford"]
    _open(browser, robot, tmp_path)
    canvas = browser.find_element(By.ID, "dhkin-canvas")
    ActionChains(browser).click_and_hold(canvas).move_by_offset(60, 25).release().perform()
    ActionChains(browser).scroll_from_origin(ScrollOrigin.from_element(canvas), 0, 200).perform()
    browser.find_element(By.ID, "dhkin-show-frames").click()
    browser.find_element(By.ID, "dhkin-home").click()
    assert_allclose(browser.execute_script("return window.dhkin.getJoints();"), home(robot), atol=0)
    assert _console_errors(browser) == []
    with pytest.raises(JavascriptException, match="expected 6 joint values"):
        browser.execute_script("window.dhkin.setJoints([1, 2]);")
    with pytest.raises(JavascriptException, match="joint 3 must be a finite number"):
        browser.execute_script("window.dhkin.setJoints([0, 0, NaN, 0, 0, 0]);")


# --------------------------------------------------------------------------- joint paths (17.6)


class _Path:
    """A hand-made stand-in for robot.ik_path's PathResult: only the fields the page reads."""

    def __init__(self, q: np.ndarray, breaks: list, singular: np.ndarray) -> None:
        self.q, self.breaks, self.singular = q, breaks, singular


def _joint_path(robot: Robot, count: int = 11) -> np.ndarray:
    """A smooth path inside the slider ranges, waypoint by waypoint."""
    ranges = joint_ranges(robot)
    s = np.linspace(0.1, 0.9, count)[:, None]
    wave = 0.5 + 0.4 * np.sin(2.0 * np.pi * s + np.arange(robot.n))
    return ranges[0] + (ranges[1] - ranges[0]) * wave


def _gappy_path(robot: Robot) -> _Path:
    """Waypoints 4..5 without a solution, a break at 4 (leaving) and 8 (a jump), 2 singular."""
    q = _joint_path(robot)
    q[4:6] = np.nan
    q[8:] += 0.5
    singular = np.zeros(len(q), dtype=bool)
    singular[2] = True
    breaks = [(8, "crosses the wrist singularity: θ5 = 0"), (4, "leaves the workspace")]
    return _Path(q, breaks, singular)


def test_page_embeds_a_joint_path_and_widens_the_sliders() -> None:
    """The path's rows (null where unsolved), sorted breaks, flags and duration are in the JSON;
    q starts at its first solved waypoint; slider ranges include every waypoint."""
    robot = ROBOTS["planar"]
    q = np.array([[np.nan, np.nan], [0.1, 4.5], [0.2, -5.0], [0.3, 0.4]])
    page = to_html(robot, joint_path=q, breaks=[(3, "jump"), (1, "enters")],
                   singular=[False, False, True, False], duration=2.5)
    model = _embedded_model(page)
    assert model["path"] == {
        "q": [None, [0.1, 4.5], [0.2, -5.0], [0.3, 0.4]],
        "breaks": [[1, "enters"], [3, "jump"]],
        "singular": [False, False, True, False],
        "duration": 2.5,
    }
    assert model["q"] == [0.1, 4.5]
    assert model["ranges"][1] == [-5.0, 4.5]
    assert _embedded_model(to_html(robot))["path"] is None
    result = _gappy_path(robot)
    assert _embedded_model(to_html(robot, joint_path=result))["path"]["breaks"][0] == [
        4, "leaves the workspace"]


def test_joint_path_bad_input_raises() -> None:
    """A path of the wrong width, with no solved waypoint, a bad duration, or options
    without a path raise a DHKinError naming the argument."""
    robot = ROBOTS["planar"]
    with pytest.raises(DHKinError, match=r"`joint_path` must be a joint path of shape \(N, 2\)"):
        to_html(robot, joint_path=np.zeros((3, 3)))
    with pytest.raises(DHKinError, match="no waypoint with a solution"):
        to_html(robot, joint_path=np.full((3, 2), np.nan))
    with pytest.raises(DHKinError, match="`duration` must be a finite number > 0"):
        to_html(robot, joint_path=np.zeros((3, 2)), duration=0)
    with pytest.raises(DHKinError, match="describe a `joint_path`"):
        to_html(robot, breaks=[(1, "x")])


def _path_state(driver) -> dict:
    return driver.execute_script(
        "const time = document.getElementById('dhkin-path-time');"
        "const readout = document.getElementById('dhkin-path-readout');"
        "const status = document.getElementById('dhkin-path-status');"
        "return {time: Number(time.getAttribute('data-value')), max: Number(time.max),"
        " waypoint: Number(readout.getAttribute('data-waypoint')),"
        " state: status.getAttribute('data-state'),"
        " status: status.textContent, button: document.getElementById('dhkin-play').textContent,"
        " hidden: document.getElementById('dhkin-path').hidden, q: window.dhkin.getJoints()};"
    )


def _seek(driver, time: float) -> dict:
    """Move the page's time slider as a user does (an input event), then read the state."""
    driver.execute_script(
        "const el = document.getElementById('dhkin-path-time'); el.value = String(arguments[0]);"
        " el.dispatchEvent(new Event('input'));", time)
    return _path_state(driver)


def test_browser_time_slider_moves_the_arm_along_the_path(browser, tmp_path: Path) -> None:
    """Keyboard steps on the time slider give q interpolated between waypoints, and the
    displayed pose is fk of it; the path section starts at waypoint 0."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    robot = ROBOTS["stanford"]
    q = _joint_path(robot)
    path = write_html(robot, tmp_path / "arm.html", joint_path=q, duration=2.0)
    browser.get(path.as_uri())
    browser.get_log("browser")
    state = _path_state(browser)
    assert (state["hidden"], state["time"], state["max"]) == (False, 0.0, 2.0)
    assert state["button"] == "Play"
    assert_allclose(state["q"], q[0], atol=0)
    browser.find_element(By.ID, "dhkin-path-time").send_keys(Keys.ARROW_RIGHT * 150)
    state = _path_state(browser)
    s = state["time"] / 2.0 * (len(q) - 1)
    assert 0 < s < len(q) - 1
    assert s != round(s)
    expected = np.array([np.interp(s, np.arange(len(q)), q[:, j]) for j in range(robot.n)])
    assert_allclose(state["q"], expected, atol=1e-12)
    assert state["waypoint"] == round(s)
    assert_allclose(_displayed(browser)["pose"], robot.fk(expected), atol=TOL)
    assert _console_errors(browser) == []


def test_browser_path_states_breaks_gaps_and_singular_waypoints(browser, tmp_path: Path) -> None:
    """At an unsolved waypoint the arm stays at the last solved one; across a break it jumps
    (no interpolation); the status names the break's reason and the singular waypoint."""
    robot = ROBOTS["stanford"]
    result = _gappy_path(robot)
    q = result.q
    _open_path = write_html(robot, tmp_path / "arm.html", joint_path=result, duration=10.0)
    browser.get(_open_path.as_uri())
    browser.get_log("browser")
    per_waypoint = 10.0 / (len(q) - 1)
    state = _seek(browser, 2 * per_waypoint)
    assert (state["waypoint"], state["state"]) == (2, "singular")
    assert_allclose(state["q"], q[2], atol=1e-12)
    state = _seek(browser, 4 * per_waypoint)
    assert (state["state"], state["waypoint"]) == ("break", 4)
    assert "leaves the workspace" in state["status"]
    assert "no solution" in state["status"]
    assert_allclose(state["q"], q[3], atol=0)  # held at waypoint 3, the last solved one
    state = _seek(browser, 5.2 * per_waypoint)
    assert state["state"] == "no-solution"
    assert state["status"].endswith("no solution (showing waypoint 3): leaves the workspace")
    assert_allclose(state["q"], q[3], atol=0)
    state = _seek(browser, 7.6 * per_waypoint)  # between 7 and 8, across the second break
    assert_allclose(state["q"], q[7], atol=0)
    assert (state["waypoint"], state["state"]) == (8, "break")
    assert "θ5 = 0" in state["status"]
    state = _seek(browser, 6.5 * per_waypoint)  # between two solved waypoints: halfway
    assert_allclose(state["q"], (q[6] + q[7]) / 2, atol=1e-12)
    assert _console_errors(browser) == []


def test_browser_play_and_pause(browser, tmp_path: Path) -> None:
    """play() advances the time and the arm with it; pause() stops it; played to the end the
    arm is at the last waypoint and the button offers Play again."""
    import time

    robot = ROBOTS["planar"]
    q = _joint_path(robot, count=21)
    _open(browser, robot, tmp_path)
    # no path: the path section is hidden and empty
    assert browser.execute_script(
        "const box = document.getElementById('dhkin-path');"
        " return [box.hidden, box.children.length];"
    ) == [True, 0]
    browser.execute_script("window.dhkin.setPath(arguments[0], {duration: 30});", q.tolist())
    browser.execute_script("window.dhkin.play();")
    assert _path_state(browser)["button"] == "Pause"
    time.sleep(0.6)
    browser.execute_script("window.dhkin.pause();")
    paused = _path_state(browser)
    assert paused["button"] == "Play"
    assert 0.2 < paused["time"] < 5.0
    s = paused["time"] / 30.0 * (len(q) - 1)
    assert_allclose(paused["q"], [np.interp(s, np.arange(len(q)), q[:, j]) for j in range(2)],
                    atol=1e-12)
    time.sleep(0.3)
    assert _path_state(browser)["time"] == paused["time"]
    browser.execute_script("window.dhkin.setPath(arguments[0], {duration: 0.3});", q.tolist())
    browser.execute_script("window.dhkin.play();")
    time.sleep(1.0)
    done = _path_state(browser)
    assert (done["time"], done["button"], done["waypoint"]) == (0.3, "Play", len(q) - 1)
    assert_allclose(done["q"], q[-1], atol=0)
    assert_allclose(_displayed(browser)["pose"], robot.fk(q[-1]), atol=TOL)
    assert _console_errors(browser) == []


def test_browser_bad_set_path_and_play_without_a_path(browser, tmp_path: Path) -> None:
    """setPath throws on a row of the wrong length, a partly NaN row, a bad break or
    duration; play() without a path throws."""
    from selenium.common.exceptions import JavascriptException

    _open(browser, ROBOTS["planar"], tmp_path)
    with pytest.raises(JavascriptException, match="no joint path"):
        browser.execute_script("window.dhkin.play();")
    for call, message in [
        ("[[0, 1], [2]]", "waypoint 1: expected 2 joint values or null, got 1"),
        ("[[0, 1], [NaN, 2]]", "waypoint 1: joint 1 must be a finite number"),
        ("[[0, 1]], {breaks: [[3, 'x']]}", "break 0: waypoint 3 is not among 0..0"),
        ("[[0, 1]], {duration: -1}", "duration must be a positive number"),
        ("[null, [NaN, NaN]]", "no waypoint has a solution"),
    ]:
        with pytest.raises(JavascriptException, match=re.escape(message)):
            browser.execute_script(f"window.dhkin.setPath({call});")
