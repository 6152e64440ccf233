r"""The DH playground: a local web page where the table is edited live and every IK solution shown.

``dhkin serve [ROBOT]`` (issue 22) runs :func:`serve`: a small HTTP server on the
loopback interface that serves one page and a JSON API backed by dhkin itself.
The page is the viewer of :mod:`dhkin.viewer` (its renderer, sliders and pose
panel, ``window.dhkin.setJoints/getJoints/getPose``) with, beside it:

- the DH table as editable cells (a, α, d, θ/offset, R/P, limits) in either
  convention, in rad or deg and m or mm, checked by :meth:`dhkin.Robot.from_table`
  (a bad cell shows that message beside it); presets (the seed's examples and the
  built-in arms, :mod:`dhkin.models`); export of the robot file
  (:func:`dhkin.files.dumps`) and of the URDF (:meth:`dhkin.Robot.to_urdf`);
- what each parameter measures, drawn on the arm: along the common normal of
  :math:`z_{i-1}` and :math:`z_i` the length :math:`a_i`, about it the twist
  :math:`\alpha_i`, along and about :math:`z_{i-1}` the offset :math:`d_i` and the
  angle :math:`\theta_i` (seed §3.2.1, Figure 3.6; Craig's indices in the modified
  convention);
- a target frame that the mouse drags (along or about its axes) and the list of
  every solution of :meth:`dhkin.Robot.ik` for it (``limits=False``: each with its
  branch, error and limit status), the unreachable or singular reason in the words
  ``robot.ik`` uses; the other solutions can be drawn as ghosts;
- the derivation: each :math:`A_i` (3.10) and :math:`T_n^0` (3.3) in the seed's
  notation (:func:`dhkin.symbolic.to_latex`, rendered by the vendored KaTeX as
  MathML), and the frame assignment of §3.2.2–3.2.3 (:func:`dhkin.frames.explain`).

The server holds no state: every request carries the table it is about. It reads
no file (the ROBOT argument is loaded by the command line before the server
starts) and writes none (exports are downloads made by the browser). It answers
only requests addressed to the loopback host it listens on, with a JSON body of at
most :data:`MAX_BODY` bytes; anything else gets a 4xx status with a message.

The API (all ``POST``, JSON in and out): ``/api/solve`` (the table, a target pose
and the joints: the viewer's model and every IK solution), ``/api/derivation``,
``/api/export`` and ``/api/preset``; ``GET /api/presets`` lists the presets.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import signal
import sys
import threading
import warnings
import webbrowser
from collections.abc import Callable, Mapping
from concurrent.futures import ProcessPoolExecutor
from functools import lru_cache
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any

import numpy as np
import numpy.typing as npt

from dhkin._validate import as_joint_values, as_transform
from dhkin.errors import DHKinError, RobotDefinitionError
from dhkin.robot import Robot

__all__ = [
    "HOST",
    "MAX_BODY",
    "PRESETS",
    "Playground",
    "derivation",
    "export",
    "make_server",
    "robot_from_spec",
    "serve",
    "solve",
    "spec_from_robot",
]

FloatArray = npt.NDArray[np.float64]

HOST = "127.0.0.1"
"""The only interface the playground listens on."""

MAX_BODY = 256 * 1024
"""The largest request body accepted [bytes]; a longer one gets 413."""

PRESETS: dict[str, str] = {
    "planar_elbow": "planar elbow (seed Example 3.1)",
    "cylindrical": "cylindrical arm (Example 3.2)",
    "spherical_wrist": "spherical wrist (Example 3.3)",
    "cylindrical_wrist": "cylindrical arm + wrist (Example 3.4)",
    "stanford": "Stanford manipulator (Example 3.5)",
    "scara": "SCARA (Example 3.6)",
    "articulated": "articulated arm (Table 4.1, Examples 4.2-4.3)",
    "spherical_arm": "spherical arm (Figure 4.10)",
}
"""The seed's worked examples, by model name; every other built-in model follows them."""

ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0}
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3}

_STATIC = {
    "/": ("playground.html", "text/html; charset=utf-8"),
    "/katex.min.js": ("katex.min.js", "text/javascript; charset=utf-8"),
    "/katex-LICENSE.txt": ("katex-LICENSE.txt", "text/plain; charset=utf-8"),
}
"""Every path served from disk, each a fixed file of dhkin's package data: no path of a
request ever names a file."""


# ---------------------------------------------------------------------------- the table


def _field(spec: Mapping[str, Any], key: str, kind: type | tuple[type, ...], default: Any) -> Any:
    value = spec.get(key, default)
    if not isinstance(value, kind) or (isinstance(value, bool) and kind is not bool):
        raise DHKinError(f"`{key}` must be {_kind_name(kind)}, got {value!r}.")
    return value


def _kind_name(kind: type | tuple[type, ...]) -> str:
    names = {list: "a list", str: "a string", dict: "an object", bool: "true or false"}
    kinds = kind if isinstance(kind, tuple) else (kind,)
    return " or ".join(names.get(k, k.__name__) for k in kinds)


def _choice(spec: Mapping[str, Any], key: str, options: Mapping[str, Any] | tuple[str, ...],
            default: str) -> str:
    value = _field(spec, key, str, default)
    if value not in options:
        raise DHKinError(f"`{key}` must be one of {', '.join(options)}, got {value!r}.")
    return str(value)


def _scaled(value: Any, scale: float) -> Any:
    """A number times ``scale``; anything else unchanged, for from_table to name."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return value * scale
    return value


def _number(value: Any) -> Any:
    """A cell as a number where it reads as one; the text otherwise (from_table names it)."""
    if isinstance(value, str):
        text = value.strip()
        try:
            return float(text)
        except ValueError:
            return text
    return value


def robot_from_spec(spec: Any) -> Robot:
    """The robot of the page's table, checked by :meth:`Robot.from_table`.

    Parameters
    ----------
    spec : dict
        ``rows``: one ``[a, alpha, d, theta]`` per link (numbers, or cell text);
        ``kinds``: ``"RRP..."``; ``convention``: ``"standard"`` or ``"modified"``;
        ``angleUnit``: ``"rad"`` or ``"deg"`` and ``lengthUnit``: ``"m"`` or ``"mm"``,
        the units of the rows and limits; ``qlim``: per joint ``[low, high]`` with
        ``null`` for an open side, or ``null``; optional ``base`` and ``tool`` (16
        numbers, row-major, metres), ``names`` (one per row, or null) and ``name``.

    Raises
    ------
    RobotDefinitionError
        From :meth:`Robot.from_table`, naming the joint and the field.
    DHKinError
        If ``spec`` is not such an object.

    Examples
    --------
    >>> robot = robot_from_spec({"rows": [[500, 0, 0, 90]], "kinds": "R",
    ...                          "angleUnit": "deg", "lengthUnit": "mm"})
    >>> robot.table.round(4).tolist()
    [[0.5, 0.0, 0.0, 1.5708]]
    """
    if not isinstance(spec, Mapping):
        raise DHKinError(f"the robot must be an object with `rows` and `kinds`, got {spec!r}.")
    rows = _field(spec, "rows", list, None)
    kinds = _field(spec, "kinds", str, "R" * len(rows))
    convention = _choice(spec, "convention", ("standard", "modified"), "standard")
    angle_unit = _choice(spec, "angleUnit", ANGLE_UNITS, "rad")
    metres = LENGTH_UNITS[_choice(spec, "lengthUnit", LENGTH_UNITS, "m")]
    if len(kinds) != len(rows):
        raise RobotDefinitionError(
            f"`kinds` must give one letter per row: {len(rows)} rows, got {kinds!r}.",
            field="kind",
        )
    table = []
    for i, row in enumerate(rows, start=1):
        if not isinstance(row, list) or len(row) != 4:
            raise RobotDefinitionError(
                f"joint {i}: a DH row must be [a, alpha, d, theta], got {row!r}.", joint=i
            )
        a, alpha, d, theta = (_number(value) for value in row)
        table.append((_scaled(a, metres), alpha, _scaled(d, metres), theta))
    limits = _limits(spec.get("qlim"), kinds, metres)
    names = spec.get("names")
    if names is not None and not (
        isinstance(names, list) and len(names) == len(rows)
        and all(name is None or isinstance(name, str) for name in names)
    ):
        raise RobotDefinitionError(
            f"`names` must give one joint name (or null) per row, got {names!r}.", field="names"
        )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the unit warning is checked by the page's units
        return Robot.from_table(
            table, kinds, convention, degrees=angle_unit == "deg", qlim=limits, names=names,
            base=_frame(spec.get("base"), "base"), tool=_frame(spec.get("tool"), "tool"),
            name=str(spec.get("name") or ""),
        )


def _limits(value: Any, kinds: str, metres: float) -> list[Any] | None:
    if value is None:
        return None
    if not isinstance(value, list) or len(value) != len(kinds):
        raise RobotDefinitionError(
            f"`qlim` must give one [low, high] per joint ({len(kinds)}), got {value!r}.",
            field="qlim",
        )
    limits: list[Any] = []
    for i, (limit, kind) in enumerate(zip(value, kinds), start=1):
        if limit is None:
            limits.append(None)
            continue
        if not isinstance(limit, list) or len(limit) != 2:
            raise RobotDefinitionError(
                f"joint {i}: `qlim` must be [low, high], got {limit!r}.", joint=i, field="qlim"
            )
        low, high = (_number(side) for side in limit)
        low = -math.inf if low in (None, "") else low
        high = math.inf if high in (None, "") else high
        for side in (low, high):
            if not isinstance(side, (int, float)) or isinstance(side, bool):
                raise RobotDefinitionError(
                    f"joint {i}: `qlim` must be a number, got {side!r} ({type(side).__name__}).",
                    joint=i, field="qlim",
                )
        scale = metres if kind == "P" else 1.0
        if math.isinf(low) and math.isinf(high):
            limits.append(None)
        else:
            limits.append((low * scale, high * scale))
    return limits


def _frame(value: Any, key: str) -> FloatArray | None:
    if value is None:
        return None
    try:
        return np.array(value, dtype=float).reshape(4, 4)
    except (TypeError, ValueError):
        raise RobotDefinitionError(
            f"`{key}` must be 16 numbers (a 4×4 pose, row-major), got {value!r}.", field=key
        ) from None


def spec_from_robot(robot: Robot) -> dict[str, Any]:
    """The page's table of ``robot``, in radians and metres (see :func:`robot_from_spec`).

    Examples
    --------
    >>> robot = Robot.from_table([(1.0, 0, 0, 0)], joints="R", qlim=[(-1, 1)])
    >>> spec = spec_from_robot(robot)
    >>> spec["rows"], spec["qlim"]
    ([[1.0, 0.0, 0.0, 0.0]], [[-1.0, 1.0]])
    >>> robot_from_spec(spec).table.tolist() == robot.table.tolist()
    True
    """
    qlim = [
        None if np.all(np.isinf(limit)) else [_finite_or_none(side) for side in limit]
        for limit in np.asarray(robot.qlim).T
    ]
    return {
        "rows": np.asarray(robot.table).tolist(),
        "kinds": robot.kinds,
        "convention": str(robot.convention),
        "angleUnit": "rad",
        "lengthUnit": "m",
        "qlim": qlim,
        "names": [joint.name for joint in robot.joints],
        "base": np.asarray(robot.base).reshape(16).tolist(),
        "tool": np.asarray(robot.tool).reshape(16).tolist(),
        "name": robot.name,
    }


def _finite_or_none(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


@lru_cache(maxsize=256)
def _robot_of(key: str) -> Robot:
    return robot_from_spec(json.loads(key))


def _key(spec: Any) -> str | None:
    """The canonical JSON of a table, the key of the caches; None if it has none."""
    try:
        return json.dumps(spec, sort_keys=True, allow_nan=False)
    except (TypeError, ValueError):
        return None


def _cached_robot(spec: Any) -> Robot:
    """:func:`robot_from_spec` through a cache keyed by the table's JSON (Robot is frozen)."""
    key = _key(spec)
    return robot_from_spec(spec) if key is None else _robot_of(key)


# ---------------------------------------------------------------------------- the API


def solve(spec: Any, target: Any = None, q: Any = None) -> dict[str, Any]:
    """The viewer's model of the table and every IK solution for ``target``.

    Parameters
    ----------
    spec : dict
        The table (:func:`robot_from_spec`).
    target : 16 numbers, optional
        The target pose, row-major, in the world frame [m]; none: no solutions asked.
    q : (n,) list, optional
        The page's joints [rad or m]: the configuration drawn, and ``q_near`` of the
        IK; ignored unless it has n entries.

    Returns
    -------
    dict
        ``model`` (the JSON of :func:`dhkin.viewer.to_html`'s page), ``sliders`` (their
        HTML), ``spec`` (the table in radians and metres) and, with a target, ``ik``:
        ``solutions`` (each ``q``, ``branch``, ``error``, ``withinLimits``), ``method``,
        ``singular``, ``reason`` and ``note``.

    Examples
    --------
    >>> spec = {"rows": [[1.0, 0, 0, 0], [1.0, 0, 0, 0]], "kinds": "RR"}
    >>> pose = Robot.from_table(spec["rows"]).fk([0.3, 0.4]).reshape(16).tolist()
    >>> [s["branch"] for s in solve(spec, pose)["ik"]["solutions"]]
    ['elbow-up']
    """
    from dhkin import viewer
    from dhkin.geometry import home

    robot = _cached_robot(spec)
    q0 = home(robot)
    if isinstance(q, list) and len(q) == robot.n:
        q0 = np.array(as_joint_values(q, robot.n), dtype=float)
    model = viewer._model(robot, q0)
    ranges = np.asarray(model["ranges"])
    sliders = "\n".join(
        viewer._slider(robot, i, float(low), float(high), float(value))
        for i, ((low, high), value) in enumerate(zip(ranges, q0), start=1)
    )
    result: dict[str, Any] = {"model": model, "sliders": sliders, "spec": spec_from_robot(robot)}
    if target is not None:
        result["ik"] = _solutions(robot, target, q0)
    return result


def _solutions(robot: Robot, target: Any, q_near: FloatArray) -> dict[str, Any]:
    try:
        T = as_transform(np.array(target, dtype=float).reshape(4, 4), name="target")
    except (TypeError, ValueError) as error:
        if isinstance(error, DHKinError):
            raise
        raise DHKinError(f"`target` must be 16 numbers (a 4×4 pose, row-major): {error}") from None
    note = ""
    if robot.n > 6:
        from dhkin.ik import srs

        if srs.applies(robot):  # every solution at the arm angle of the current joints
            psi = float(srs.arm_angle(robot, q_near))
            found = robot.ik(T, q_near=q_near, limits=False, arm_angle=psi)
            note = (f"a {robot.n}-joint S-R-S arm is redundant: shown is every solution at "
                    f"the arm angle ψ = {psi:.4g} rad of the current joints "
                    "(robot.ik(T, arm_angle=ψ)); its self-motion over ψ is robot.ik_family(T).")
        else:
            found = robot.ik(T, q_near=q_near, limits=False)
            note = (f"a {robot.n}-joint arm is redundant: shown is the solution nearest to the "
                    "current joints over its whole self-motion (robot.ik with q_near).")
    else:
        found = robot.ik(T, q_near=q_near, limits=False)
    solutions = [
        {
            "q": found.q[k].tolist(),
            "branch": "/".join(map(str, found.branches[k])),
            "error": float(found.error[k]),
            "withinLimits": bool(found.within_limits[k]),
        }
        for k in range(len(found))
    ]
    return {
        "solutions": solutions,
        "method": found.method,
        "singular": bool(found.singular),
        "reason": found.reason,
        "note": note,
    }


def derivation(spec: Any, constants: str = "symbols") -> dict[str, Any]:
    r"""The A-matrices (3.10), :math:`T_n^0` (3.3) in LaTeX, and the frame-assignment steps.

    Returns
    -------
    dict
        ``A``: one LaTeX ``bmatrix`` per link; ``T``: the entries of
        :math:`T_n^0` (no base or tool), ``aligned``; ``steps``: the sentences of
        :func:`dhkin.frames.explain`, frame 0 first; ``convention``.

    Examples
    --------
    >>> out = derivation({"rows": [[1.0, 0, 0, 0]], "kinds": "R"})
    >>> out["A"][0].splitlines()[1]
    'c_{1} & -s_{1} & 0 & a_{1} c_{1} \\\\'
    """
    if constants not in ("symbols", "numeric"):
        raise DHKinError(f"`constants` must be 'symbols' or 'numeric', got {constants!r}.")
    key = _key(spec)
    if key is None:
        return _derivation(robot_from_spec(spec), constants)
    return _derivation_of(key, constants)


@lru_cache(maxsize=64)
def _derivation_of(key: str, constants: str) -> dict[str, Any]:
    """:func:`_derivation` of the table ``key``, cached: SymPy takes a while."""
    return _derivation(_robot_of(key), constants)


def _derivation(robot: Robot, constants: str) -> dict[str, Any]:
    from dhkin import frames, symbolic

    matrices = [symbolic.to_latex(symbolic.A(robot, i, constants), matrix=True)
                for i in range(1, robot.n + 1)]
    T = symbolic.to_latex(symbolic.T(robot, 0, robot.n, constants))
    steps = [f"frame {step.frame}: {step}" for step in frames.explain(robot)]
    return {"A": matrices, "T": T, "steps": steps, "convention": str(robot.convention)}


def export(spec: Any, format: str) -> dict[str, str]:
    """The robot file (``"toml"``, ``"json"``) or the URDF (``"urdf"``) of the table, as text.

    Angles in the file are in the page's angle unit. Returns ``filename``, ``mime``
    and ``text``; the page saves it through the browser.

    Examples
    --------
    >>> out = export({"rows": [[1.0, 0, 0, 0]], "kinds": "R", "name": "one"}, "toml")
    >>> out["filename"], "[[joint]]" in out["text"]
    ('one.toml', True)
    """
    from dhkin import files

    robot = _cached_robot(spec)
    stem = "".join(c if c.isalnum() or c in "-_" else "_" for c in robot.name) or "robot"
    if format in ("toml", "json"):
        unit = "deg" if isinstance(spec, Mapping) and spec.get("angleUnit") == "deg" else "rad"
        mime = "application/toml" if format == "toml" else "application/json"
        text = files.dumps(robot, format, angle_unit=unit)
        return {"filename": f"{stem}.{format}", "mime": mime, "text": text}
    if format == "urdf":
        return {"filename": f"{stem}.urdf", "mime": "application/xml", "text": robot.to_urdf()}
    raise DHKinError(f"`format` must be 'toml', 'json' or 'urdf', got {format!r}.")


def presets() -> list[dict[str, str]]:
    """The presets: the seed's examples first, then the other built-in models."""
    from dhkin import models

    names = list(PRESETS) + [name for name in models.names() if name not in PRESETS]
    return [{"name": name, "label": PRESETS.get(name, name)} for name in names]


def preset(name: Any) -> dict[str, Any]:
    """The table of the built-in model ``name`` (see :func:`spec_from_robot`)."""
    from dhkin import models

    if not isinstance(name, str) or name not in models.names():
        raise DHKinError(f"`name` must be a built-in model ({', '.join(models.names())}), "
                         f"got {name!r}.")
    return spec_from_robot(models.get(name))


# ---------------------------------------------------------------------------- the server


class _Refusal(Exception):
    """A request refused with an HTTP status and a message."""

    def __init__(self, status: HTTPStatus, message: str) -> None:
        super().__init__(message)
        self.status = status


_ROUTES: dict[str, Callable[[Playground, Mapping[str, Any]], Any]] = {
    "/api/solve": lambda server, d: solve(d.get("robot"), d.get("target"), d.get("q")),
    "/api/derivation": lambda server, d: server.derivation(d.get("robot"),
                                                           d.get("constants", "symbols")),
    "/api/export": lambda server, d: export(d.get("robot"), d.get("format", "toml")),
    "/api/preset": lambda server, d: preset(d.get("name")),
}


class _Handler(BaseHTTPRequestHandler):
    server: Playground
    server_version = "dhkin-playground"
    sys_version = ""
    protocol_version = "HTTP/1.1"  # keep-alive: the page's requests reuse one connection

    def log_message(self, format: str, *args: Any) -> None:
        if self.server.verbose:
            sys.stderr.write(f"dhkin serve: {format % args}\n")

    def do_GET(self) -> None:
        self._answer(self._get)

    def do_POST(self) -> None:
        self._answer(self._post)

    def do_PUT(self) -> None:
        self._refuse_method()

    do_DELETE = do_PATCH = do_PUT

    def _refuse_method(self) -> None:
        self._send_json(HTTPStatus.METHOD_NOT_ALLOWED,
                        {"error": f"{self.command} is not supported: use GET or POST."})

    def _answer(self, handler: Callable[[], tuple[bytes, str]]) -> None:
        try:
            self._check_origin()
            body, mime = handler()
        except _Refusal as refusal:
            self._send_json(refusal.status, {"error": str(refusal)})
        except DHKinError as error:
            self._send_json(HTTPStatus.UNPROCESSABLE_ENTITY, {
                "error": str(error),
                "joint": getattr(error, "joint", None),
                "field": getattr(error, "field", None),
            })
        except Exception as error:  # a bug: a message, never a traceback to the page
            self._send_json(HTTPStatus.INTERNAL_SERVER_ERROR,
                            {"error": f"internal error: {type(error).__name__}: {error}"})
        else:
            self._send(HTTPStatus.OK, body, mime)

    def _check_origin(self) -> None:
        """Only requests addressed to this server (no DNS rebinding, no other site's form)."""
        port = self.server.server_address[1]
        allowed = {f"{HOST}:{port}", f"localhost:{port}"}
        host = self.headers.get("Host", "")
        if host not in allowed:
            raise _Refusal(HTTPStatus.FORBIDDEN, f"the playground answers only requests to "
                                                 f"http://{HOST}:{port}, not to host {host!r}.")
        origin = self.headers.get("Origin")
        if origin is not None and origin not in {f"http://{name}" for name in allowed}:
            raise _Refusal(HTTPStatus.FORBIDDEN, f"requests from {origin!r} are not accepted.")

    def _get(self) -> tuple[bytes, str]:
        path = self.path.split("?", 1)[0]
        if path == "/api/presets":
            return _json_bytes(presets()), "application/json"
        if path not in _STATIC:
            raise _Refusal(HTTPStatus.NOT_FOUND, f"no such page: {path[:200]!r}.")
        if path == "/":
            return self.server.page().encode("utf-8"), _STATIC[path][1]
        name, mime = _STATIC[path]
        return _data(name).encode("utf-8"), mime

    def _post(self) -> tuple[bytes, str]:
        path = self.path.split("?", 1)[0]
        route = _ROUTES.get(path)
        if route is None:
            raise _Refusal(HTTPStatus.NOT_FOUND, f"no such endpoint: {path[:200]!r}.")
        data = self._read_json()
        return _json_bytes(route(self.server, data)), "application/json"

    def _read_json(self) -> Mapping[str, Any]:
        length_text = self.headers.get("Content-Length")
        if length_text is None:
            self.close_connection = True
            raise _Refusal(HTTPStatus.LENGTH_REQUIRED, "a request body needs a Content-Length.")
        try:
            length = int(length_text)
        except ValueError:
            self.close_connection = True
            raise _Refusal(HTTPStatus.BAD_REQUEST,
                           f"Content-Length must be a number, got {length_text!r}.") from None
        if length < 0 or length > MAX_BODY:
            self.close_connection = True  # the unread body is not read
            raise _Refusal(HTTPStatus.REQUEST_ENTITY_TOO_LARGE,
                           f"the request body is {length} bytes; at most {MAX_BODY} are accepted.")
        raw = self.rfile.read(length)
        try:
            data = json.loads(raw.decode("utf-8"), parse_constant=_no_constant)
        except (UnicodeDecodeError, json.JSONDecodeError, ValueError) as error:
            raise _Refusal(HTTPStatus.BAD_REQUEST,
                           f"the request body is not JSON: {error}") from None
        if not isinstance(data, dict):
            raise _Refusal(HTTPStatus.BAD_REQUEST,
                           f"the request body must be a JSON object, got {type(data).__name__}.")
        return data

    def _send_json(self, status: HTTPStatus, data: Any) -> None:
        self._send(status, _json_bytes(data), "application/json")

    def _send(self, status: HTTPStatus, body: bytes, mime: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", mime)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Content-Security-Policy", "default-src 'self'; script-src 'self' "
                         "'unsafe-inline'; style-src 'self' 'unsafe-inline'; img-src 'self' "
                         "data:; frame-ancestors 'none'")
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)


def _no_constant(name: str) -> None:
    raise ValueError(f"{name} is not a JSON number")


def _json_bytes(data: Any) -> bytes:
    return json.dumps(_plain(data), allow_nan=False).encode("utf-8")


def _plain(value: Any) -> Any:
    """JSON-ready: non-finite numbers become null."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    return value


def _data(name: str) -> str:
    return resources.files("dhkin").joinpath("data", name).read_text(encoding="utf-8")


class Playground(ThreadingHTTPServer):
    """The playground's HTTP server, bound to :data:`HOST` (see :func:`make_server`)."""

    daemon_threads = True
    allow_reuse_address = False

    def __init__(self, robot: Robot, port: int = 0, *, verbose: bool = False,
                 derivation_process: bool = True) -> None:
        self.robot = robot
        self.verbose = verbose
        self._use_process = derivation_process
        self._pool: ProcessPoolExecutor | None = None
        self._pool_lock = threading.Lock()
        super().__init__((HOST, port), _Handler)

    def derivation(self, spec: Any, constants: Any) -> dict[str, Any]:
        """:func:`derivation`, in a worker process: SymPy takes seconds for six joints and
        would hold the interpreter's lock that the redraws of the arm need meanwhile."""
        if not self._use_process:
            return derivation(spec, constants)
        with self._pool_lock:
            if self._pool is None:
                self._pool = ProcessPoolExecutor(
                    max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                    initializer=signal.signal, initargs=(signal.SIGINT, signal.SIG_IGN),
                )
            pool = self._pool
        return pool.submit(derivation, spec, constants).result()

    def handle_error(self, request: Any, client_address: Any) -> None:
        """A connection the browser dropped is no error; anything else is one line on stderr."""
        error = sys.exc_info()[1]
        if isinstance(error, (BrokenPipeError, ConnectionResetError)):
            return
        sys.stderr.write(f"dhkin serve: {type(error).__name__}: {error}\n")

    def server_close(self) -> None:
        """Close the socket and stop the derivation's worker process."""
        super().server_close()
        with self._pool_lock:
            if self._pool is not None:
                self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = None

    @property
    def url(self) -> str:
        """The page's address, ``http://127.0.0.1:PORT/``."""
        return f"http://{HOST}:{self.server_address[1]}/"

    def page(self) -> str:
        """The page, with the starting robot and the vendored scripts inside."""
        from dhkin import __version__, viewer

        start = solve(spec_from_robot(self.robot))
        payload = json.dumps(_plain({"spec": start["spec"], "presets": presets()}),
                             allow_nan=False)
        model = json.dumps(_plain(start["model"]), allow_nan=False)
        return _data("playground.html").format(
            version=__version__,
            title=f"dhkin playground: {self.robot.name or 'robot'}".replace("<", "&lt;"),
            sliders=start["sliders"],
            pose_rows=viewer._pose_rows(),
            model=_script_safe(model),
            start=_script_safe(payload),
            kinematics=_data("kinematics.js"),
            viewer=_data("viewer.js"),
            playground=_data("playground.js"),
        )


def _script_safe(text: str) -> str:
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def make_server(robot: Robot, port: int = 0, *, verbose: bool = False,
                derivation_process: bool = True) -> Playground:
    """The playground server for ``robot`` on 127.0.0.1, not yet serving.

    Parameters
    ----------
    robot : Robot
        The arm the page starts with.
    port : int
        The TCP port; 0 picks a free one (``server.url`` says which).
    verbose : bool
        Log each request on stderr.
    derivation_process : bool
        Derive the symbolic matrices in a worker process (started on the first
        request), so that SymPy never slows the page's redraws; false: in the
        server's own threads.

    Examples
    --------
    >>> server = make_server(Robot.from_table([(1.0, 0, 0, 0)]))
    >>> server.server_address[0]
    '127.0.0.1'
    >>> server.server_close()
    """
    if not isinstance(robot, Robot):
        raise TypeError(f"`robot` must be a dhkin.Robot, got {type(robot).__name__}.")
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise DHKinError(f"`port` must be an integer in 0..65535, got {port!r}.")
    return Playground(robot, port, verbose=verbose, derivation_process=derivation_process)


def serve(robot: Robot, port: int = 0, *, open_browser: bool = True,
          echo: Callable[[str], None] = print) -> None:
    """Serve the playground of ``robot`` on 127.0.0.1 until Ctrl-C.

    Prints the address (through ``echo``), opens it in the browser unless
    ``open_browser`` is false, and on Ctrl-C (KeyboardInterrupt) closes the socket
    and returns.
    """
    server = make_server(robot, port)
    echo(f"dhkin playground on {server.url} (Ctrl-C stops it)")
    if open_browser:
        threading.Thread(target=webbrowser.open, args=(server.url,), daemon=True).start()
    try:
        server.serve_forever(poll_interval=0.2)
    except KeyboardInterrupt:
        echo("dhkin playground stopped")
    finally:
        server.server_close()
