"""Tests of dhkin.playground: the DH playground of ``dhkin serve`` (issue 22).

Three layers: the JSON API as functions (the table through Robot.from_table, every
IK solution, the derivation, exports); the server over real sockets (loopback only,
4xx with a message for bad requests, no file outside the package's page, Ctrl-C);
and the page in headless Chromium through Selenium (the viewer's fixture), where
the drawn frames are read back against ``fk_all``, the listed solutions against
``robot.ik`` and the redraw time is measured and printed. The browser tests take
the how-to's screenshots when ``DHKIN_DOC_SCREENSHOTS=1``.
"""

from __future__ import annotations

import http.client
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import dhkin
from dhkin import DHKinError, Robot, RobotDefinitionError, files, frames, models, symbolic
from dhkin.playground import (
    HOST,
    MAX_BODY,
    derivation,
    export,
    make_server,
    preset,
    presets,
    robot_from_spec,
    solve,
    spec_from_robot,
)
from tests.test_viewer import browser  # noqa: F401  (the headless Chromium fixture)

TOL = 1e-9
REDRAW_TARGET_MS = 50.0
"""Issue 22's target for an edit or a target move of a 6-joint arm, IK request included."""
REDRAW_GUARD_MS = 4 * REDRAW_TARGET_MS
"""What the tests assert on the median: a guard against regressions that holds on a shared
two-core CI machine; the measured figure is printed beside the target."""
ROOT = Path(__file__).resolve().parents[1]
SCREENSHOTS = ROOT / "docs" / "howto" / "images"


def _pose(robot: Robot, q: np.ndarray) -> list[float]:
    return robot.fk(q).reshape(16).tolist()


def _targets(robot: Robot, count: int, seed: int) -> np.ndarray:
    """Poses fk(q) of random configurations away from the zero configuration's singularities."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1.2, 1.2, size=(count, robot.n)) + 0.3
    prismatic = np.array([kind == "P" for kind in robot.kinds])
    q[:, prismatic] = rng.uniform(0.2, 0.5, size=(count, int(prismatic.sum())))
    return robot.fk(q)


# --------------------------------------------------------------------------- the table


def test_units_and_conventions_of_the_table_match_from_table() -> None:
    """A table in deg and mm is the table in rad and m; limits scale by the joint's kind."""
    rows_si = [[0.0, np.pi / 2, 0.4, 0.1], [0.3, 0.0, 0.0, -0.2], [0.0, -np.pi / 2, 0.25, 0.0]]
    qlim_si = [(-1.0, 2.0), (0.1, 0.6), None]
    expected = Robot.from_table(rows_si, "RPR", "modified", qlim=qlim_si)
    rows = [[a * 1000, np.degrees(alpha), d * 1000, np.degrees(theta)]
            for a, alpha, d, theta in rows_si]
    spec = {"rows": rows, "kinds": "RPR", "convention": "modified", "angleUnit": "deg",
            "lengthUnit": "mm", "qlim": [[np.degrees(-1.0), np.degrees(2.0)], [100, 600], None]}
    robot = robot_from_spec(spec)
    assert robot.convention == expected.convention
    assert_allclose(robot.table, expected.table, atol=1e-15)
    assert_allclose(robot.qlim, expected.qlim, atol=1e-15)
    # cells arrive as text from the page; blank limits are open sides
    text = {"rows": [[str(v) for v in row] for row in rows_si], "kinds": "RPR",
            "qlim": [["-1", ""], None, None]}
    assert_allclose(robot_from_spec(text).table, expected.table, atol=0)
    assert robot_from_spec(text).qlim[:, 0].tolist() == [-1.0, np.inf]


@pytest.mark.parametrize(("cell", "value"), [("alpha", "abc"), ("a", ""), ("theta", "nan"),
                                             ("alpha", 90.0)])
def test_a_bad_cell_gets_the_message_of_from_table(cell: str, value: object) -> None:
    """Issue 22: a bad value gets exactly Robot.from_table's message, naming joint and field."""
    rows: list[list[object]] = [[0.5, 0.0, 0.0, 0.0], [0.4, 0.0, 0.0, 0.0]]
    rows[1][("a", "alpha", "d", "theta").index(cell)] = value
    with pytest.raises(RobotDefinitionError) as expected:
        Robot.from_table([[float(v) if isinstance(v, str) and v != "abc" and v else v
                           for v in row] for row in rows])
    with pytest.raises(RobotDefinitionError) as raised:
        robot_from_spec({"rows": rows, "kinds": "RR"})
    assert str(raised.value) == str(expected.value)
    assert (raised.value.joint, raised.value.field) == (2, cell)


def test_malformed_tables_raise_named_errors() -> None:
    """Rows, kinds, units and limits of the wrong form raise a DHKinError saying which."""
    with pytest.raises(DHKinError, match="`rows` must be a list"):
        robot_from_spec({"rows": "nope"})
    with pytest.raises(RobotDefinitionError, match="one letter per row"):
        robot_from_spec({"rows": [[1, 0, 0, 0]], "kinds": "RR"})
    with pytest.raises(DHKinError, match="`angleUnit` must be one of rad, deg"):
        robot_from_spec({"rows": [[1, 0, 0, 0]], "angleUnit": "grad"})
    with pytest.raises(RobotDefinitionError, match=r"joint 1: `qlim` must be a number"):
        robot_from_spec({"rows": [[1, 0, 0, 0]], "qlim": [["x", 1]]})
    with pytest.raises(RobotDefinitionError, match="reversed") as raised:
        robot_from_spec({"rows": [[1, 0, 0, 0]], "qlim": [[1, 0]]})
    assert raised.value.field == "qlim"
    with pytest.raises(DHKinError, match="must be an object"):
        robot_from_spec([1, 2])
    with pytest.raises(RobotDefinitionError, match="one joint name"):
        robot_from_spec({"rows": [[1, 0, 0, 0]], "names": ["a", "b"]})


@pytest.mark.parametrize("name", ["puma560", "stanford", "scara", "panda", "cylindrical"])
def test_spec_round_trips_every_model(name: str) -> None:
    """spec_from_robot and robot_from_spec round-trip a model: table, kinds, limits, base, tool."""
    robot = models.get(name)
    back = robot_from_spec(json.loads(json.dumps(spec_from_robot(robot))))
    assert back.kinds == robot.kinds
    assert back.convention == robot.convention
    assert np.array_equal(back.table, robot.table)
    assert np.array_equal(back.qlim, robot.qlim)
    assert np.array_equal(back.base, robot.base)
    assert np.array_equal(back.tool, robot.tool)
    assert preset(name) == spec_from_robot(robot)


def test_presets_put_the_seed_examples_first_and_cover_every_model() -> None:
    """Presets: the seed's worked examples first, every built-in model once."""
    names = [entry["name"] for entry in presets()]
    assert sorted(names) == sorted(models.names())
    assert names[:2] == ["planar_elbow", "cylindrical"]
    assert "Example 3.5" in presets()[names.index("stanford")]["label"]
    with pytest.raises(DHKinError, match="built-in model"):
        preset("../../etc/passwd")


# --------------------------------------------------------------------------- solutions


@pytest.mark.parametrize("name", ["puma560", "stanford", "ur5", "scara", "planar_elbow"])
def test_solve_lists_every_solution_of_robot_ik(name: str) -> None:
    """Every solution robot.ik(limits=False) finds, same order, branch, error and limit status."""
    robot = models.get(name)
    spec = spec_from_robot(robot)
    q_near = np.full(robot.n, 0.1)
    for T in _targets(robot, 4, seed=5):
        listed = solve(spec, T.reshape(16).tolist(), q_near.tolist())["ik"]
        expected = robot.ik(T, q_near=q_near, limits=False)
        assert len(listed["solutions"]) == len(expected) > 0
        assert_allclose([s["q"] for s in listed["solutions"]], expected.q, atol=0)
        branches = ["/".join(b) for b in expected.branches]
        assert [s["branch"] for s in listed["solutions"]] == branches
        assert [s["withinLimits"] for s in listed["solutions"]] == expected.within_limits.tolist()
        assert_allclose([s["error"] for s in listed["solutions"]], expected.error, atol=0)
        assert listed["method"] == expected.method


def test_unreachable_singular_and_redundant_targets_say_why() -> None:
    """No solution: robot.ik's reason; a singular pose: its reason; 7 joints: the note."""
    robot = models.get("puma560")
    spec = spec_from_robot(robot)
    far = np.eye(4)
    far[0, 3] = 5.0
    listed = solve(spec, far.reshape(16).tolist())["ik"]
    assert listed["solutions"] == []
    assert listed["reason"] == robot.ik(far, limits=False).reason
    assert "unreachable" in listed["reason"]
    zero = np.zeros(robot.n)
    singular = solve(spec, _pose(robot, zero), zero.tolist())["ik"]
    assert singular["singular"] is True
    assert singular["reason"] == robot.ik(robot.fk(zero), q_near=zero, limits=False).reason
    panda = models.get("panda")
    q = np.full(7, 0.3)
    redundant = solve(spec_from_robot(panda), _pose(panda, q), q.tolist())["ik"]
    assert "self-motion" in redundant["note"]
    assert len(redundant["solutions"]) == 1
    nearest = panda.ik(panda.fk(q), q_near=q, limits=False)
    assert_allclose(redundant["solutions"][0]["q"], nearest.q[0], atol=1e-12)
    iiwa = models.get("iiwa14")
    srs_arm = solve(spec_from_robot(iiwa), _pose(iiwa, q), q.tolist())["ik"]
    assert "arm angle" in srs_arm["note"]
    assert len(srs_arm["solutions"]) == 8  # every solution at the current arm angle
    assert min(np.max(np.abs(np.array(s["q"]) - q)) for s in srs_arm["solutions"]) < 1e-9
    assert solve(spec, _pose(robot, zero))["ik"]["note"] == ""


def test_solve_model_is_the_viewers_and_bad_targets_raise() -> None:
    """The model drawn is the viewer's for the table; a target that is not a pose raises."""
    from dhkin import viewer

    robot = models.get("stanford")
    q = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    answer = solve(spec_from_robot(robot), None, q)
    assert "ik" not in answer
    assert answer["model"] == viewer._model(robot, np.array(q))
    assert answer["sliders"].count('type="range"') == robot.n
    assert solve(spec_from_robot(robot), None, [1, 2])["model"]["q"] == viewer.home(robot).tolist()
    with pytest.raises(DHKinError, match="target"):
        solve(spec_from_robot(robot), [1, 2, 3])
    with pytest.raises(DHKinError):
        solve(spec_from_robot(robot), (2 * np.eye(4)).reshape(16).tolist())


# --------------------------------------------------------------------------- derivation, export


def test_derivation_is_symbolic_in_the_seeds_notation_and_explain() -> None:
    """A_i and T_n^0 are to_latex of dhkin.symbolic; the steps are frames.explain's."""
    robot = models.get("stanford")
    out = derivation(spec_from_robot(robot))
    assert out["A"] == [symbolic.to_latex(symbolic.A(robot, i, "symbols"), matrix=True)
                        for i in range(1, 7)]
    assert out["T"] == symbolic.to_latex(symbolic.T(robot, 0, 6, "symbols"))
    assert out["steps"] == [f"frame {s.frame}: {s}" for s in frames.explain(robot)]
    assert "c_{1}" in out["A"][0]
    assert "d_{3}" in out["A"][2]
    numeric = derivation(spec_from_robot(robot), "numeric")
    assert numeric["A"][0] == symbolic.to_latex(symbolic.A(robot, 1), matrix=True)
    with pytest.raises(DHKinError, match="`constants`"):
        derivation(spec_from_robot(robot), "words")


@pytest.mark.parametrize("unit", ["rad", "deg"])
def test_exports_are_the_robot_file_and_the_urdf(unit: str) -> None:
    """TOML and JSON exports load back to the table; the URDF is robot.to_urdf()."""
    robot = models.get("scara")
    spec = spec_from_robot(robot) | {"angleUnit": unit}
    if unit == "deg":
        spec["rows"] = [[a, np.degrees(al), d, np.degrees(th)] for a, al, d, th in spec["rows"]]
        spec["qlim"] = [None if lim is None else
                        [np.degrees(v) if kind == "R" and v is not None else v for v in lim]
                        for lim, kind in zip(spec["qlim"], robot.kinds)]
    for format in ("toml", "json"):
        out = export(spec, format)
        assert out["filename"] == f"scara.{format}"
        back = files.loads(out["text"], format)
        assert_allclose(back.table, robot.table, atol=1e-12)
        assert_allclose(back.qlim, robot.qlim, atol=1e-12)
        assert ('angle_unit = "deg"' in out["text"]) == (format == "toml" and unit == "deg")
    assert export(spec, "urdf")["text"] == robot_from_spec(spec).to_urdf()
    with pytest.raises(DHKinError, match="`format`"):
        export(spec, "../robot.toml")


# --------------------------------------------------------------------------- the server


@pytest.fixture(scope="module")
def server() -> Iterator[dhkin.playground.Playground]:
    """The playground of the PUMA 560 on a free loopback port, serving in a thread (it holds
    no state: one serves the module, and its derivation worker starts once)."""
    playground = make_server(models.get("puma560"))
    thread = threading.Thread(target=playground.serve_forever, kwargs={"poll_interval": 0.05})
    thread.start()
    try:
        yield playground
    finally:
        playground.shutdown()
        playground.server_close()
        thread.join(timeout=10)


def _request(server, method: str, path: str, body: bytes | None = None,
             headers: dict[str, str] | None = None) -> tuple[int, dict, bytes]:
    connection = http.client.HTTPConnection(HOST, server.server_address[1], timeout=30)
    try:
        connection.request(method, path, body=body, headers=headers or {})
        response = connection.getresponse()
        raw = response.read()
        return response.status, dict(response.getheaders()), raw
    finally:
        connection.close()


def _post(server, path: str, data: object) -> tuple[int, dict]:
    status, _, raw = _request(server, "POST", path, json.dumps(data).encode(),
                              {"Content-Type": "application/json"})
    return status, json.loads(raw)


def test_server_listens_on_loopback_only(server) -> None:
    """Bound to 127.0.0.1: another address of this machine is refused."""
    assert server.server_address[0] == "127.0.0.1"
    assert server.url == f"http://127.0.0.1:{server.server_address[1]}/"
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.connect(("192.0.2.1", 9))  # no packet is sent: this picks the outgoing address
        address = probe.getsockname()[0]
    except OSError:
        address = None
    finally:
        probe.close()
    if address is None or address.startswith("127."):
        pytest.skip("this machine has no address besides loopback to try")
    with pytest.raises(ConnectionRefusedError):
        socket.create_connection((address, server.server_address[1]), timeout=2).close()


def test_server_serves_the_page_and_the_vendored_katex(server) -> None:
    """GET / is the page with the viewer and playground scripts; KaTeX is served from dhkin."""
    status, headers, page = _request(server, "GET", "/")
    assert status == 200
    assert headers["Content-Type"].startswith("text/html")
    text = page.decode()
    for name in ("setTable", "setTarget", "getSolutions", "setJoints", "dhkinKinematics"):
        assert name in text
    assert "https://" not in text
    assert "http://" not in text.replace("http://www.w3.org", "")
    status, _, katex = _request(server, "GET", "/katex.min.js")
    assert status == 200
    assert b"katex" in katex[:400]
    status, _, licence = _request(server, "GET", "/katex-LICENSE.txt")
    assert status == 200
    assert b"MIT License" in licence


@pytest.mark.parametrize("path", [
    "/../../../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "/data/viewer.js",
    "/..%2fpyproject.toml", "//etc/passwd", "/katex.min.js/../../robot.py", "/api/../cli.py",
])
def test_server_refuses_path_traversal(server, path: str) -> None:
    """Issue 22: no path reads a file: anything but the fixed pages is 404 with a message."""
    status, headers, raw = _request(server, "GET", path)
    assert status == 404
    assert headers["Content-Type"] == "application/json"
    assert "no such page" in json.loads(raw)["error"]
    assert b"root:" not in raw
    assert b"import" not in raw


def test_server_answers_bad_requests_with_4xx_and_a_message(server) -> None:
    """Bad JSON 400, not an object 400, too long 413, no length 411, bad host or origin 403,
    unknown endpoint 404, other methods 405, a bad table 422 naming joint and field."""
    port = server.server_address[1]
    json_header = {"Content-Type": "application/json"}
    cases = [
        (("POST", "/api/solve", b"{not json", json_header), 400, "not JSON"),
        (("POST", "/api/solve", b"NaN", json_header), 400, "not JSON"),
        (("POST", "/api/solve", b"[1, 2]", json_header), 400, "JSON object"),
        (("POST", "/api/solve", b"\xff\xfe", json_header), 400, "not JSON"),
        (("POST", "/api/solve", b"x" * (MAX_BODY + 1), json_header), 413, "at most"),
        (("POST", "/api/nothing", b"{}", json_header), 404, "no such endpoint"),
        (("PUT", "/api/solve", b"{}", json_header), 405, "not supported"),
        (("GET", "/", None, {"Host": f"evil.example:{port}"}), 403, "answers only"),
        (("POST", "/api/solve", b"{}", json_header | {"Origin": "http://evil.example"}), 403,
         "not accepted"),
    ]
    for (method, path, body, headers), expected, words in cases:
        status, _reply_headers, raw = _request(server, method, path, body, headers)
        assert status == expected, (method, path, raw)
        message = json.loads(raw)["error"]
        assert words in message
        assert "Traceback" not in message
    connection = http.client.HTTPConnection(HOST, port, timeout=30)
    connection.putrequest("POST", "/api/solve")
    connection.endheaders()
    response = connection.getresponse()
    assert response.status == 411
    assert "Content-Length" in json.loads(response.read())["error"]
    connection.close()
    status, answer = _post(server, "/api/solve", {"robot": {"rows": [[1, "abc", 0, 0]]}})
    assert status == 422
    assert answer == {"error": "joint 1: `alpha` must be a number, got 'abc' (str).",
                      "joint": 1, "field": "alpha"}
    status, answer = _post(server, "/api/solve", {"robot": None})
    assert status == 422
    assert "must be an object" in answer["error"]


def test_server_api_matches_the_functions(server) -> None:
    """POST /api/solve, /api/derivation, /api/export, /api/preset and GET /api/presets
    answer what the functions return (infinite limits as null)."""
    robot = models.get("puma560")
    spec = spec_from_robot(robot)
    target = _pose(robot, np.full(6, 0.4))
    status, answer = _post(server, "/api/solve", {"robot": spec, "target": target})
    assert status == 200
    assert answer["ik"] == solve(spec, target)["ik"]
    status, answer = _post(server, "/api/export", {"robot": spec, "format": "json"})
    assert status == 200
    assert answer == export(spec, "json")
    status, answer = _post(server, "/api/preset", {"name": "stanford"})
    assert status == 200
    assert answer["kinds"] == "RRPRRR"
    status, _, raw = _request(server, "GET", "/api/presets")
    assert status == 200
    assert json.loads(raw) == presets()


def test_make_server_checks_its_arguments() -> None:
    """A robot that is not a Robot and a port out of range raise."""
    with pytest.raises(TypeError, match=r"dhkin\.Robot"):
        make_server("puma560")  # type: ignore[arg-type]
    with pytest.raises(DHKinError, match="`port`"):
        make_server(models.get("planar_elbow"), port=70000)


def test_cli_serve_prints_its_address_and_stops_cleanly_on_ctrl_c() -> None:
    """`dhkin serve ROBOT --no-browser --port 0` serves the page; SIGINT stops it with status 0."""
    environment = os.environ | {"PYTHONPATH": str(ROOT / "src")}
    process = subprocess.Popen(
        [sys.executable, "-m", "dhkin", "serve", "planar_elbow", "--no-browser", "--port", "0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=environment,
    )
    try:
        assert process.stdout is not None
        line = process.stdout.readline()
        assert line.startswith("dhkin playground on http://127.0.0.1:"), line
        port = int(line.split("127.0.0.1:")[1].split("/")[0])
        connection = http.client.HTTPConnection(HOST, port, timeout=60)
        connection.request("GET", "/")
        response = connection.getresponse()
        assert response.status == 200
        assert b"setTable" in response.read()
        spec = spec_from_robot(models.get("planar_elbow"))
        connection.request("POST", "/api/derivation", json.dumps({"robot": spec}),
                           {"Content-Type": "application/json"})
        response = connection.getresponse()  # from the worker process, which Ctrl-C also stops
        assert response.status == 200
        assert json.loads(response.read()) == derivation(spec)
        connection.close()
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 0
    assert "stopped" in out
    assert "Traceback" not in err
    assert "KeyboardInterrupt" not in err


# --------------------------------------------------------------------------- the page in Chromium


@pytest.fixture
def page(browser, server):  # noqa: F811
    """The playground open in headless Chromium, its first answer shown."""
    browser.set_window_size(1600, 950)
    browser.get(server.url)
    browser.set_script_timeout(60)
    _settle(browser)
    _wait_for_derivation(browser)
    browser.get_log("browser")
    return browser


def _wait_for_derivation(driver) -> None:
    """Wait until the derivation (SymPy on the server, seconds) is shown: the redraw timings
    are those of the arm and its solutions, not of a derivation computed at the same time."""
    for _ in range(600):
        if not driver.execute_script("return window.dhkin.busy().deriving;"):
            return
        time.sleep(0.05)
    raise AssertionError("the derivation did not appear within 30 s")


def _settle(driver) -> dict:
    return driver.execute_async_script(
        "const done = arguments[arguments.length - 1];"
        "const wait = () => window.dhkin && window.dhkin.idle ? window.dhkin.idle().then(done)"
        " : setTimeout(wait, 20); wait();"
    )


def _call(driver, script: str, *args: object) -> dict:
    """Run a script that ends in a promise of the page; returns its value and the time [ms]."""
    return driver.execute_async_script(
        "const done = arguments[arguments.length - 1];"
        "const t0 = performance.now();"
        f"Promise.resolve((() => {{ {script} }})()).then((value) =>"
        " done({value: value, ms: performance.now() - t0}),"
        " (error) => done({error: String(error)}));",
        *args,
    )


def _console_errors(driver, refused_tables: bool = False) -> list[dict]:
    """The console's errors; with ``refused_tables``, less Chromium's record of the 422s that
    refused a bad table (the page shows their message)."""
    return [
        entry for entry in driver.get_log("browser")
        if entry["level"] in ("SEVERE", "ERROR")
        and not (refused_tables and entry["source"] == "network"
                 and "/api/solve" in entry["message"] and "422" in entry["message"])
    ]


def _screenshot(driver, name: str) -> None:
    if os.environ.get("DHKIN_DOC_SCREENSHOTS") == "1":
        SCREENSHOTS.mkdir(parents=True, exist_ok=True)
        driver.save_screenshot(str(SCREENSHOTS / f"{name}.png"))


def _frames_of(driver, n: int) -> np.ndarray:
    return np.array(driver.execute_script("return window.dhkin.getFrames();")).reshape(n + 1, 4, 4)


def test_browser_editing_a_cell_redraws_the_frames_of_fk_all(page) -> None:
    """Typing a new a2 into its cell redraws every frame as the new table's fk_all (1e-9)."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    robot = models.get("puma560")
    q = np.array(page.execute_script("return window.dhkin.getJoints();"))
    assert_allclose(_frames_of(page, 6), robot.fk_all(q), atol=TOL)
    cell = page.find_element(By.CSS_SELECTOR, '#pg-table input[data-row="1"][data-field="a"]')
    cell.send_keys(Keys.CONTROL, "a")
    cell.send_keys("0.5")
    _settle(page)
    table = robot.table.copy()
    table[1, 0] = 0.5
    edited = Robot.from_table(table, robot.kinds, qlim=robot.qlim.T)
    q = np.array(page.execute_script("return window.dhkin.getJoints();"))
    assert_allclose(_frames_of(page, 6), edited.fk_all(q), atol=TOL)
    assert_allclose(np.array(page.execute_script("return window.dhkin.getPose();")).reshape(4, 4),
                    edited.fk(q), atol=TOL)
    # every edit of the 6-joint table redraws with its IK request within the target
    timings, parts = [], []
    for value in np.linspace(0.40, 0.46, 12):
        answer = _call(page, f"const c = document.querySelector('#pg-table input[data-row=\"1\"]"
                             f"[data-field=\"a\"]'); c.value = '{float(value)!r}';"
                             " c.dispatchEvent(new Event('input')); return window.dhkin.idle();")
        assert answer["value"]["ok"], answer
        timings.append(answer["ms"])
        parts.append(page.execute_script("return window.dhkin.lastTiming();"))
        table[1, 0] = float(value)
    edited = Robot.from_table(table, robot.kinds, qlim=robot.qlim.T)
    q = np.array(page.execute_script("return window.dhkin.getJoints();"))
    assert_allclose(_frames_of(page, 6), edited.fk_all(q), atol=TOL)
    median = statistics.median(timings)
    print(f"\nplayground cell edit -> redraw with IK, 6 joints: median {median:.1f} ms, "
          f"max {max(timings):.1f} ms over {len(timings)} edits, "
          f"target {REDRAW_TARGET_MS:.0f} ms (request "
          f"{statistics.median(p['request'] for p in parts):.1f} ms, redraw "
          f"{statistics.median(p['draw'] for p in parts):.1f} ms)")
    assert median < REDRAW_GUARD_MS
    assert _console_errors(page) == []


@pytest.mark.parametrize("name", ["puma560", "stanford", "scara", "ur5"])
def test_browser_listed_solutions_equal_robot_ik(page, name: str) -> None:
    """setTable then setTarget: getSolutions() and the list on the page equal robot.ik's."""
    from selenium.webdriver.common.by import By

    robot = models.get(name)
    answer = _call(page, "return window.dhkin.setTable(arguments[0], arguments[1], arguments[2]);",
                   robot.table.tolist(), robot.kinds, str(robot.convention))
    assert answer["value"]["ok"], answer
    plain = Robot.from_table(robot.table, robot.kinds, robot.convention)
    _wait_for_derivation(page)  # dragging the target leaves the derivation as it is
    q = np.array(page.execute_script("return window.dhkin.getJoints();"))
    assert_allclose(_frames_of(page, robot.n), plain.fk_all(q), atol=TOL)
    timings, parts = [], []
    for T in _targets(plain, 8, seed=9):
        q_near = np.array(page.execute_script("return window.dhkin.getJoints();"))
        answer = _call(page, "return window.dhkin.setTarget(arguments[0]);", T.reshape(16).tolist())
        assert answer["value"]["ok"], answer
        timings.append(answer["ms"])
        parts.append(page.execute_script("return window.dhkin.lastTiming();"))
        expected = plain.ik(T, q_near=q_near, limits=False)
        listed = page.execute_script("return window.dhkin.getSolutions();")
        assert len(listed) == len(expected) > 0
        assert_allclose([s["q"] for s in listed], expected.q, atol=1e-12)
        assert [s["branch"] for s in listed] == ["/".join(b) for b in expected.branches]
        rows = page.find_elements(By.CSS_SELECTOR, "#pg-solution-rows tr[data-solution]")
        assert [row.find_elements(By.TAG_NAME, "td")[1].text for row in rows] == \
            ["/".join(b) for b in expected.branches]
        q = np.array(page.execute_script("return window.dhkin.getJoints();"))
        assert_allclose(plain.fk(q), T, atol=1e-9)  # the arm shows one of them
        assert_allclose(_frames_of(page, robot.n), plain.fk_all(q), atol=TOL)
    rows[-1].click()
    assert_allclose(page.execute_script("return window.dhkin.getJoints();"), expected.q[-1],
                    atol=0)
    median = statistics.median(timings)
    print(f"\nplayground setTarget -> solutions listed and drawn, {name} ({robot.n} joints): "
          f"median {median:.1f} ms, max {max(timings):.1f} ms over {len(timings)} targets, "
          f"target {REDRAW_TARGET_MS:.0f} ms "
          f"(request {statistics.median(p['request'] for p in parts):.1f} ms, redraw "
          f"{statistics.median(p['draw'] for p in parts):.1f} ms)")
    if robot.n == 6:
        assert median < REDRAW_GUARD_MS
    if name == "puma560":
        _screenshot(page, "playground-solutions")
    assert _console_errors(page) == []


def test_browser_bad_cell_shows_the_from_table_message(page) -> None:
    """A bad value shows Robot.from_table's message beside its row; fixing it clears it."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    cell = page.find_element(By.CSS_SELECTOR, '#pg-table input[data-row="2"][data-field="alpha"]')
    cell.send_keys(Keys.CONTROL, "a")
    cell.send_keys("90")
    _settle(page)
    robot = models.get("puma560")
    table = robot.table.copy()
    table[2, 1] = 90.0
    with pytest.raises(RobotDefinitionError) as expected:
        Robot.from_table(table, robot.kinds)
    message = page.find_element(By.CSS_SELECTOR, '#pg-table [data-message="2"]').text
    assert message == str(expected.value)
    assert "pg-bad" in cell.get_attribute("class")
    _screenshot(page, "playground-bad-cell")
    cell.send_keys(Keys.CONTROL, "a")
    cell.send_keys("-1.5707963267948966")
    _settle(page)
    assert page.find_element(By.CSS_SELECTOR, '#pg-table [data-message="2"]').text == ""
    assert "pg-bad" not in cell.get_attribute("class")
    assert _console_errors(page, refused_tables=True) == []


def test_browser_units_presets_and_redundant_arms(page) -> None:
    """deg/mm cells show the same arm; a preset loads; a 7-joint arm shows the note."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    robot = models.get("puma560")
    Select(page.find_element(By.ID, "pg-angle-unit")).select_by_value("deg")
    Select(page.find_element(By.ID, "pg-length-unit")).select_by_value("mm")
    _settle(page)
    shown = page.find_element(By.CSS_SELECTOR, '#pg-table input[data-row="1"][data-field="a"]')
    assert float(shown.get_attribute("value")) == pytest.approx(robot.table[1, 0] * 1000, abs=1e-9)
    q = np.array(page.execute_script("return window.dhkin.getJoints();"))
    assert_allclose(_frames_of(page, 6), robot.fk_all(q), atol=TOL)
    _screenshot(page, "playground-table")
    Select(page.find_element(By.ID, "pg-preset")).select_by_value("panda")
    page.execute_script("return 0;")
    for _ in range(100):
        if page.execute_script("return window.dhkin.model.table.length;") == 7:
            break
        time.sleep(0.05)
    _settle(page)
    panda = models.get("panda")
    q = np.array(page.execute_script("return window.dhkin.getJoints();"))
    assert_allclose(_frames_of(page, 7), panda.fk_all(q), atol=TOL)
    status = page.execute_script("return window.dhkin.getStatus();")
    assert "self-motion" in status
    assert "nearest to the current joints" in status
    assert len(page.execute_script("return window.dhkin.getSolutions();")) == 1
    assert _console_errors(page) == []


def test_browser_unreachable_target_says_why(page) -> None:
    """A target beyond reach lists nothing and shows robot.ik's reason in the page."""
    robot = models.get("puma560")
    far = np.eye(4)
    far[:3, 3] = [3.0, 0.0, 0.5]
    answer = _call(page, "return window.dhkin.setTarget(arguments[0]);", far.reshape(16).tolist())
    assert answer["value"]["ok"]
    assert page.execute_script("return window.dhkin.getSolutions();") == []
    q = np.array(page.execute_script("return window.dhkin.getJoints();"))
    reason = robot.ik(far, q_near=q, limits=False).reason
    assert page.execute_script("return window.dhkin.getStatus();") == f"no solution: {reason}"
    from selenium.common.exceptions import JavascriptException

    with pytest.raises(JavascriptException, match="expected 16 finite numbers"):
        page.execute_script("window.dhkin.setTarget([1, 2, 3]);")
    with pytest.raises(JavascriptException, match="one letter R or P per row"):
        page.execute_script("window.dhkin.setTable([[1, 0, 0, 0]], 'X');")


def test_browser_dragging_a_target_handle_moves_it_and_resolves(page) -> None:
    """Dragging the target's x handle moves the target along its x-axis and re-solves."""
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    robot = models.get("puma560")
    q = np.array([0.2, -0.6, 0.3, 0.4, 0.5, 0.6])
    _call(page, "window.dhkin.setJoints(arguments[0]);"
                " return window.dhkin.setTarget(window.dhkin.getPose());", q.tolist())
    before = np.array(page.execute_script("return window.dhkin.getTarget();")).reshape(4, 4)
    tip = page.execute_script(
        "const T = window.dhkin.getTarget(), L = 0.3 * window.dhkin.model.scale;"
        "return window.dhkin.project([T[3] + L * T[0], T[7] + L * T[4], T[11] + L * T[8]]);")
    canvas = page.find_element(By.ID, "dhkin-canvas")
    size = canvas.size
    ActionChains(page).move_to_element_with_offset(
        canvas, tip[0] - size["width"] / 2, tip[1] - size["height"] / 2
    ).click_and_hold().move_by_offset(-25, 0).move_by_offset(-25, 0).release().perform()
    _settle(page)
    after = np.array(page.execute_script("return window.dhkin.getTarget();")).reshape(4, 4)
    moved = after[:3, 3] - before[:3, 3]
    assert np.linalg.norm(moved) > 1e-3
    assert_allclose(np.cross(moved, before[:3, 0]), 0, atol=1e-12)  # along its x-axis
    assert_allclose(after[:3, :3], before[:3, :3], atol=0)
    q_now = np.array(page.execute_script("return window.dhkin.getJoints();"))
    listed = page.execute_script("return window.dhkin.getSolutions();")
    expected = robot.ik(after, q_near=q_now, limits=False)
    assert_allclose([s["q"] for s in listed], expected.q, atol=1e-9)
    _screenshot(page, "playground-drag")
    assert _console_errors(page) == []


def test_browser_derivation_is_rendered_by_katex(page) -> None:
    """The A-matrices and T_n^0 appear as MathML from the vendored KaTeX; the steps listed."""
    from selenium.webdriver.common.by import By

    equations = page.find_elements(By.CSS_SELECTOR, "#pg-derivation .pg-eq")
    robot = models.get("puma560")
    out = derivation(spec_from_robot(robot))
    assert [e.get_attribute("data-tex") for e in equations][1:7] == \
        [f"A_{{{i}}} = {matrix}" for i, matrix in enumerate(out["A"], start=1)]
    assert len(page.find_elements(By.CSS_SELECTOR, "#pg-derivation math")) == len(equations) == 9
    assert not page.find_elements(By.CSS_SELECTOR, "#pg-derivation .katex-error")
    steps = [li.text for li in page.find_elements(By.CSS_SELECTOR, "#pg-steps li")]
    assert steps == out["steps"]
    _screenshot(page, "playground-derivation")
    assert _console_errors(page) == []


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_browser_set_table_draws_fk_all_in_both_conventions(page, convention: str) -> None:
    """setTable(rows, kinds, convention) with skew axes, offsets and a prismatic joint: for
    random q every frame drawn is that table's fk_all to 1e-9."""
    rows = [[0.2, 0.7, 0.1, 0.3], [0.3, -1.1, 0.2, 0.5], [0.1, 0.4, 0.25, -0.2],
            [0.15, np.pi / 2, 0.0, 0.1]]
    robot = Robot.from_table(rows, "RPRR", convention)
    answer = _call(page, "return window.dhkin.setTable(arguments[0], 'RPRR', arguments[1]);",
                   rows, convention)
    assert answer["value"]["ok"], answer
    assert page.execute_script("return window.dhkin.model.convention;") == convention
    q = np.random.default_rng(21).uniform(-1.0, 1.0, size=(5, 4))
    drawn = page.execute_script(
        "return arguments[0].map((q) => { window.dhkin.setJoints(q);"
        " return window.dhkin.getFrames(); });", q.tolist())
    assert_allclose(np.array(drawn).reshape(5, 5, 4, 4), robot.fk_all(q), atol=TOL)
    head = page.execute_script("return document.getElementById('pg-head-a').textContent;")
    assert head == ("a(i−1)" if convention == "modified" else "a")
    assert _console_errors(page) == []


def test_browser_rows_are_added_and_removed_and_exports_download(page) -> None:
    """'add row' appends a zero revolute row, '−' removes one (frames stay fk_all); the export
    buttons download export()'s file of the table on the page."""
    from selenium.webdriver.common.by import By

    robot = models.get("puma560")
    page.find_element(By.ID, "pg-add-row").click()
    _settle(page)
    grown = Robot.from_table(np.vstack([robot.table, np.zeros(4)]), robot.kinds + "R",
                             qlim=[*robot.qlim.T, None])
    assert page.execute_script("return window.dhkin.model.table.length;") == 7
    q = np.array(page.execute_script("return window.dhkin.getJoints();"))
    assert_allclose(_frames_of(page, 7), grown.fk_all(q), atol=TOL)
    page.find_element(By.CSS_SELECTOR, '#pg-table button[data-remove="0"]').click()
    _settle(page)
    shrunk = Robot.from_table(grown.table[1:], grown.kinds[1:], qlim=grown.qlim.T[1:])
    q = np.array(page.execute_script("return window.dhkin.getJoints();"))
    assert_allclose(_frames_of(page, 6), shrunk.fk_all(q), atol=TOL)
    page.execute_script(  # record what would be saved, instead of saving it
        "window.pgDownloads = []; const blobs = {}; const create = URL.createObjectURL;"
        "URL.createObjectURL = (blob) => { const url = create(blob); blobs[url] = blob;"
        " return url; };"
        "HTMLAnchorElement.prototype.click = function () { const name = this.download;"
        " blobs[this.href].text().then((text) => window.pgDownloads.push([name, text])); };")
    names = [*(joint.name for joint in robot.joints[1:]), None]  # names follow their rows
    spec = spec_from_robot(shrunk) | {"name": robot.name, "names": names}
    for format in ("toml", "urdf"):
        page.find_element(By.CSS_SELECTOR, f'button[data-export="{format}"]').click()
    for _ in range(200):
        downloads = page.execute_script("return window.pgDownloads;")
        if len(downloads) == 2:
            break
        time.sleep(0.05)
    by_name = dict(downloads)
    assert sorted(by_name) == ["puma560.toml", "puma560.urdf"]
    assert_allclose(files.loads(by_name["puma560.toml"]).table, shrunk.table, atol=1e-12)
    assert by_name["puma560.urdf"] == export(spec, "urdf")["text"]
    assert _console_errors(page) == []
