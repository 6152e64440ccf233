/* dhkin playground (dhkin serve): the DH table live, a target to drag, every IK solution.
 *
 * Part of dhkin (MIT licence). Runs on top of viewer.js (the renderer, the joint
 * sliders, the pose panel and window.dhkin.setJoints/getJoints/getPose/getFrames)
 * and talks to dhkin's server (dhkin.playground) through a small JSON API:
 * /api/solve checks the table with Robot.from_table and answers the viewer's model
 * and robot.ik's solutions for the target; /api/derivation, /api/export and
 * /api/preset the rest. Adds to window.dhkin: setTable(rows, kinds, convention),
 * setTarget(pose16), getTarget(), getSolutions(), getStatus(), choose(k), idle(),
 * busy() and lastTiming(); the first two return a Promise that settles once the page shows
 * the answer (the arm, its frames and the solution list redrawn).
 */
(function () {
  "use strict";

  var K = window.dhkinKinematics;
  var api = window.dhkin;
  var start = JSON.parse(document.getElementById("pg-start").textContent);
  var DEG = Math.PI / 180;
  var ANGLE = { rad: 1, deg: DEG };
  var LENGTH = { m: 1, mm: 1e-3 };
  var FIELDS = ["a", "alpha", "d", "theta", "low", "high"];

  var state = {
    cells: [],            // one {kind, name, a, alpha, d, theta, low, high} per row (text)
    convention: "standard",
    angleUnit: "rad",
    lengthUnit: "m",
    extra: {},            // base, tool, name: carried through, not edited
    target: null,         // 16 numbers, row-major, world frame [m]
    answer: null,         // the last /api/solve answer's "ik"
    lastOutcome: { ok: true },
    chosen: -1,
    appliedKey: null,
    timing: null,
  };

  var $ = function (id) { return document.getElementById(id); };

  // ------------------------------------------------------------------ units

  function isAngle(field, kind) {
    return field === "alpha" || field === "theta" || ((field === "low" || field === "high") && kind === "R");
  }

  function factor(field, kind) {
    return isAngle(field, kind) ? ANGLE[state.angleUnit] : LENGTH[state.lengthUnit];
  }

  /* A number in SI (rad, m) as a cell's text in the page's units. */
  function cellText(value, field, kind, round) {
    if (value === null || value === undefined) {
      return "";
    }
    var shown = value / factor(field, kind);
    return String(round ? Number(shown.toPrecision(12)) : shown);
  }

  function cellsFromSpec(spec, round) {
    return spec.rows.map(function (row, i) {
      var kind = spec.kinds.charAt(i);
      var limit = spec.qlim ? spec.qlim[i] : null;
      var cell = { kind: kind, name: spec.names ? spec.names[i] || null : null };
      ["a", "alpha", "d", "theta"].forEach(function (field, k) {
        cell[field] = cellText(row[k], field, kind, round);
      });
      cell.low = limit ? cellText(limit[0], "low", kind, round) : "";
      cell.high = limit ? cellText(limit[1], "high", kind, round) : "";
      return cell;
    });
  }

  function convertUnits(angleUnit, lengthUnit) {
    var before = { angle: ANGLE[state.angleUnit], length: LENGTH[state.lengthUnit] };
    state.cells.forEach(function (cell) {
      FIELDS.forEach(function (field) {
        var value = Number(cell[field]);
        if (cell[field].trim() === "" || !isFinite(value)) {
          return; // text that is not a number stays as typed, for the check to name
        }
        var si = value * (isAngle(field, cell.kind) ? before.angle : before.length);
        var after = isAngle(field, cell.kind) ? ANGLE[angleUnit] : LENGTH[lengthUnit];
        cell[field] = String(Number((si / after).toPrecision(12)));
      });
    });
    state.angleUnit = angleUnit;
    state.lengthUnit = lengthUnit;
  }

  /* The table as /api/solve reads it (dhkin.playground.robot_from_spec). */
  function spec() {
    var cells = state.cells;
    return {
      rows: cells.map(function (c) { return [c.a, c.alpha, c.d, c.theta]; }),
      kinds: cells.map(function (c) { return c.kind; }).join(""),
      convention: state.convention,
      angleUnit: state.angleUnit,
      lengthUnit: state.lengthUnit,
      qlim: cells.map(function (c) { return c.low.trim() === "" && c.high.trim() === "" ? null : [c.low, c.high]; }),
      names: cells.map(function (c) { return c.name || null; }),
      base: state.extra.base || null,
      tool: state.extra.tool || null,
      name: state.extra.name || "",
    };
  }

  // ------------------------------------------------------------------ the table

  function renderTable() {
    var body = $("pg-rows");
    body.textContent = "";
    state.cells.forEach(function (cell, i) {
      var tr = document.createElement("tr");
      tr.setAttribute("data-row", String(i));
      var index = document.createElement("td");
      index.textContent = String(i + 1);
      tr.appendChild(index);
      var kindCell = document.createElement("td");
      var kind = document.createElement("select");
      kind.setAttribute("data-row", String(i));
      kind.setAttribute("data-field", "kind");
      ["R", "P"].forEach(function (letter) {
        var option = document.createElement("option");
        option.value = letter;
        option.textContent = letter;
        kind.appendChild(option);
      });
      kind.value = cell.kind;
      kind.addEventListener("change", function () { cell.kind = kind.value; edited(); });
      kindCell.appendChild(kind);
      tr.appendChild(kindCell);
      FIELDS.forEach(function (field) {
        var td = document.createElement("td");
        var input = document.createElement("input");
        input.type = "text";
        input.spellcheck = false;
        input.setAttribute("data-row", String(i));
        input.setAttribute("data-field", field);
        input.setAttribute("aria-label", field + " of row " + (i + 1));
        input.value = cell[field];
        input.title = title(field, cell.kind);
        input.addEventListener("input", function () { cell[field] = input.value; edited(); });
        td.appendChild(input);
        tr.appendChild(td);
      });
      var remove = document.createElement("td");
      var button = document.createElement("button");
      button.type = "button";
      button.textContent = "−";
      button.title = "remove row " + (i + 1);
      button.setAttribute("data-remove", String(i));
      button.addEventListener("click", function () {
        state.cells.splice(i, 1);
        renderTable();
        edited(true);
      });
      remove.appendChild(button);
      tr.appendChild(remove);
      body.appendChild(tr);
      var below = document.createElement("tr");
      below.className = "pg-message-row";
      var message = document.createElement("td");
      message.className = "pg-message";
      message.colSpan = 9;
      message.setAttribute("data-message", String(i));
      below.appendChild(message);
      body.appendChild(below);
    });
    var modified = state.convention === "modified";
    $("pg-head-a").textContent = modified ? "a(i−1)" : "a";
    $("pg-head-alpha").textContent = modified ? "α(i−1)" : "α";
    $("pg-formula").textContent = (modified
      ? "A_i = Rot_x(α_{i−1}) Trans_x(a_{i−1}) Rot_z(θ_i) Trans_z(d_i) (Craig)"
      : "A_i = Rot_z(θ_i) Trans_z(d_i) Trans_x(a_i) Rot_x(α_i) (seed eq. 3.10)") +
      "; θ is the offset of a revolute joint, d of a prismatic one; lengths in " +
      state.lengthUnit + ", angles and revolute limits in " + state.angleUnit + ".";
  }

  function title(field, kind) {
    var unit = isAngle(field, kind) ? state.angleUnit : state.lengthUnit;
    var words = {
      a: "length of the common normal of z(i−1) and z(i)", alpha: "twist about the common normal x(i)",
      d: kind === "P" ? "offset of the prismatic joint variable along z(i−1)" : "offset along z(i−1)",
      theta: kind === "R" ? "offset of the joint angle about z(i−1)" : "angle about z(i−1)",
      low: "lower joint limit (blank: none)", high: "upper joint limit (blank: none)",
    };
    return words[field] + " [" + unit + "]";
  }

  function clearMessages() {
    document.querySelectorAll("#pg-table .pg-bad").forEach(function (el) { el.classList.remove("pg-bad"); });
    document.querySelectorAll("#pg-table [data-message]").forEach(function (el) { el.textContent = ""; });
    $("pg-table-error").textContent = "";
  }

  function showTableError(error) {
    clearMessages();
    var row = error.joint ? error.joint - 1 : -1;
    var fields = error.field === "qlim" ? ["low", "high"] : [error.field];
    var placed = false;
    if (row >= 0 && row < state.cells.length) {
      fields.forEach(function (field) {
        var cell = document.querySelector('#pg-table [data-row="' + row + '"][data-field="' + field + '"]');
        if (cell) {
          cell.classList.add("pg-bad");
        }
      });
      var message = document.querySelector('#pg-table [data-message="' + row + '"]');
      message.textContent = error.error;
      placed = true;
    }
    if (!placed) {
      $("pg-table-error").textContent = error.error;
    }
  }

  /* A cell changed: redraw (and re-solve); a row count change starts from home. */
  function edited(rows) {
    if (rows) {
      state.resetJoints = true;
    }
    scheduleDerivation();
    return requestSolve();
  }

  // ------------------------------------------------------------------ server

  function post(path, body) {
    return fetch(path, {
      method: "POST",
      headers: { "Content-Type": "application/json" },
      body: JSON.stringify(body),
    }).then(function (response) {
      return response.json().then(function (data) {
        if (!response.ok) {
          data.status = response.status;
          throw data;
        }
        return data;
      });
    });
  }

  var inflight = false, dirty = false, waiters = [], idlers = [];

  /* Ask /api/solve for the current table and target; requests never overlap and the
   * latest state always gets an answer. Settles with {ok, error?}. */
  function requestSolve() {
    return new Promise(function (resolve) {
      waiters.push(resolve);
      dirty = true;
      pump();
    });
  }

  function pump() {
    if (inflight) {
      return;
    }
    if (!dirty) {
      var waiting = idlers;
      idlers = [];
      waiting.forEach(function (resolve) { resolve(state.lastOutcome); });
      return;
    }
    dirty = false;
    inflight = true;
    var batch = waiters;
    waiters = [];
    var started = performance.now();
    var table = spec();
    var key = JSON.stringify(table);
    var sameRobot = key === state.appliedKey;
    var body = {
      robot: table,
      target: state.target,
      q: state.resetJoints && !sameRobot ? null : api.getJoints(),
    };
    var outcome;
    var answered = started;
    post("/api/solve", body).then(function (answer) {
      answered = performance.now();
      apply(answer, key);
      outcome = { ok: true };
    }, function (error) {
      if (error && error.error !== undefined) {
        showTableError(error);
        outcome = { ok: false, error: error.error };
      } else {
        $("pg-table-error").textContent = "the playground server does not answer: " + error;
        outcome = { ok: false, error: String(error) };
      }
    }).then(function () {
      var now = performance.now();
      state.timing = { total: now - started, request: answered - started, draw: now - answered };
      inflight = false;
      state.lastOutcome = outcome;
      batch.forEach(function (resolve) { resolve(outcome); });
      pump();
    });
  }

  /* Show an answer with one redraw: the new model where the table changed, the joints of
   * the solution nearest to those the request was made from (the arm follows the target). */
  function apply(answer, key) {
    clearMessages();
    var q = null;
    if (answer.ik) {
      state.answer = answer.ik;
      state.chosen = nearest(answer.ik.solutions, answer.model.q);
      q = state.chosen >= 0 ? answer.ik.solutions[state.chosen].q : null;
    }
    if (key !== state.appliedKey) {
      $("dhkin-joints").innerHTML = answer.sliders;
      var resize = !state.appliedKey || answer.model.table.length !== api.model.table.length || state.resetView;
      api.setModel(answer.model, q || answer.model.q);
      if (resize) {
        api.resetView();
      }
      state.appliedKey = key;
      state.resetJoints = false;
      state.resetView = false;
    } else if (q) {
      api.setJoints(q);
    } else {
      api.redraw();
    }
    renderSolutions();
  }

  /* The index of the solution nearest to q (-1 if there is none). */
  function nearest(solutions, q) {
    var best = -1, bestDistance = Infinity;
    solutions.forEach(function (solution, k) {
      var distance = 0;
      for (var i = 0; i < q.length; i++) {
        distance += Math.pow(solution.q[i] - q[i], 2);
      }
      if (distance < bestDistance) {
        best = k;
        bestDistance = distance;
      }
    });
    return best;
  }

  // ------------------------------------------------------------------ solutions

  function renderSolutions() {
    var body = $("pg-solution-rows");
    body.textContent = "";
    var status = $("pg-ik-status");
    status.className = "";
    var answer = state.answer;
    if (!answer) {
      status.textContent = "";
      return;
    }
    var count = answer.solutions.length;
    var text = count + " solution" + (count === 1 ? "" : "s") + " (" + answer.method + ")";
    if (count === 0) {
      text = "no solution: " + answer.reason;
      status.className = "pg-warn";
    } else if (answer.singular) {
      text += "; singular: " + answer.reason;
      status.className = "pg-warn";
    }
    if (answer.note) {
      text += ". Note: " + answer.note;
    }
    status.textContent = text;
    var kinds = api.model.kinds;
    answer.solutions.forEach(function (solution, k) {
      var tr = document.createElement("tr");
      tr.setAttribute("data-solution", String(k));
      if (k === state.chosen) {
        tr.className = "pg-chosen";
      }
      var values = solution.q.map(function (value, i) {
        return kinds.charAt(i) === "P"
          ? (value / LENGTH[state.lengthUnit]).toFixed(state.lengthUnit === "mm" ? 1 : 3)
          : (value / ANGLE[state.angleUnit]).toFixed(state.angleUnit === "deg" ? 1 : 3);
      }).join(" ");
      [String(k + 1), solution.branch || "—", values, solution.error.toExponential(1),
        solution.withinLimits ? "within" : "outside"].forEach(function (content, column) {
        var td = document.createElement("td");
        td.textContent = content;
        if (column === 1) {
          td.className = "pg-branch";
        }
        if (column === 4 && !solution.withinLimits) {
          td.className = "pg-out";
        }
        tr.appendChild(td);
      });
      tr.addEventListener("click", function () { choose(k); });
      body.appendChild(tr);
    });
  }

  function choose(k) {
    var solutions = state.answer ? state.answer.solutions : [];
    if (!(k >= 0 && k < solutions.length)) {
      throw new Error("dhkin.choose: no solution " + k + " (there are " + solutions.length + ").");
    }
    state.chosen = k;
    api.setJoints(solutions[k].q);
    renderSolutions();
  }

  // ------------------------------------------------------------------ drawing

  var COLORS = { x: "#d62728", y: "#2ca02c", z: "#1f77b4", a: "#8c564b", alpha: "#e377c2", d: "#17becf", theta: "#bcbd22", ghost: "#c7c7c7" };

  function column(T, j) { return [T[j], T[4 + j], T[8 + j]]; }
  function origin(T) { return [T[3], T[7], T[11]]; }
  function add(u, v, s) { return [u[0] + s * v[0], u[1] + s * v[1], u[2] + s * v[2]]; }
  function dot(u, v) { return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]; }
  function cross(u, v) { return [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]; }

  /* An arc about unit axis w at centre c from direction u to direction v (both normal to w). */
  function arc(c, w, u, v, radius, color, label) {
    var angle = Math.atan2(dot(w, cross(u, v)), dot(u, v));
    var items = [];
    if (Math.abs(angle) < 1e-9) {
      return items;
    }
    var side = cross(w, u), steps = Math.max(3, Math.ceil(Math.abs(angle) / 0.15));
    var previous = add(c, u, radius);
    for (var k = 1; k <= steps; k++) {
      var t = angle * k / steps;
      var point = add(add(c, u, radius * Math.cos(t)), side, radius * Math.sin(t));
      items.push({ type: "line", points: [previous, point], color: color, width: 2 });
      previous = point;
    }
    var middle = add(add(c, u, 1.25 * radius * Math.cos(angle / 2)), side, 1.25 * radius * Math.sin(angle / 2));
    items.push({ type: "text", points: [middle], text: label, color: color });
    return items;
  }

  function segment(p, direction, length, color, label) {
    if (Math.abs(length) < 1e-12) {
      return [];
    }
    var end = add(p, direction, length);
    return [
      { type: "line", points: [p, end], color: color, width: 3 },
      { type: "text", points: [add(add(p, direction, length / 2), [0, 0, 1], 0)], text: label, color: color },
    ];
  }

  /* What each row measures (seed §3.2.1, Figure 3.6): the common normal and a along it,
   * alpha about it, d along and theta about the joint axis; Craig's indices when modified. */
  function parameters(frames, q, labels) {
    var items = [], model = api.model, radius = 0.07 * model.scale;
    for (var i = 1; i < frames.length; i++) {
      var F = frames[i - 1], G = frames[i], row = model.table[i - 1];
      var prismatic = model.kinds.charAt(i - 1) === "P";
      var d = row[2] + (prismatic ? q[i - 1] : 0);
      var tag = labels ? String(i) : "";
      var before = labels ? String(i - 1) : "";
      if (model.convention === "modified") {
        var corner = add(origin(F), column(F, 0), row[0]);
        items = items.concat(segment(origin(F), column(F, 0), row[0], COLORS.a, labels ? "a" + before : ""));
        items = items.concat(arc(corner, column(F, 0), column(F, 2), column(G, 2), radius, COLORS.alpha, labels ? "α" + before : ""));
        items = items.concat(segment(corner, column(G, 2), d, COLORS.d, labels ? "d" + tag : ""));
        items = items.concat(arc(origin(G), column(G, 2), column(F, 0), column(G, 0), radius, COLORS.theta, labels ? "θ" + tag : ""));
      } else {
        var foot = add(origin(F), column(F, 2), d);
        items = items.concat(segment(origin(F), column(F, 2), d, COLORS.d, labels ? "d" + tag : ""));
        items = items.concat(arc(foot, column(F, 2), column(F, 0), column(G, 0), radius, COLORS.theta, labels ? "θ" + tag : ""));
        items = items.concat(segment(foot, column(G, 0), row[0], COLORS.a, labels ? "a" + tag : ""));
        items = items.concat(arc(origin(G), column(G, 0), column(F, 2), column(G, 2), radius, COLORS.alpha, labels ? "α" + tag : ""));
      }
    }
    return items.filter(function (item) { return item.type !== "text" || item.text; });
  }

  function ghost(q) {
    var model = api.model, result = K.forward(model, q), frames = result.frames, items = [];
    for (var i = 1; i < frames.length; i++) {
      var F = frames[i - 1];
      var corner = model.convention === "modified"
        ? add(origin(F), column(F, 0), model.table[i - 1][0])
        : add(origin(F), column(F, 2), result.d[i - 1]);
      items.push({ type: "line", points: [origin(F), corner], color: COLORS.ghost, width: 3 });
      items.push({ type: "line", points: [corner, origin(frames[i])], color: COLORS.ghost, width: 3 });
    }
    if (model.hasTool) {
      items.push({ type: "line", points: [origin(frames[frames.length - 1]), origin(result.tool)], color: COLORS.ghost, width: 2 });
    }
    return items;
  }

  function targetLength() { return 0.3 * api.model.scale; }

  function handles() {
    if (!state.target) {
      return [];
    }
    var o = origin(state.target), L = targetLength();
    return [0, 1, 2].map(function (j) { return add(o, column(state.target, j), L); });
  }

  api.overlay = function (result, options) {
    var items = [];
    if (state.answer && $("pg-ghosts").checked) {
      state.answer.solutions.forEach(function (solution, k) {
        if (k !== state.chosen) {
          items = items.concat(ghost(solution.q));
        }
      });
    }
    if ($("pg-show-parameters").checked) {
      items = items.concat(parameters(result.frames, api.getJoints(), options.labels));
    }
    if (state.target) {
      var o = origin(state.target), tips = handles(), colors = [COLORS.x, COLORS.y, COLORS.z];
      tips.forEach(function (tip, j) {
        items.push({ type: "line", points: [o, tip], color: colors[j], width: 5 });
        items.push({ type: "text", points: [tip], text: "\u25cf", color: colors[j] });
      });
      if (options.labels) {
        items.push({ type: "text", points: [add(o, column(state.target, 2), -0.12 * api.model.scale)], text: "target", color: "#333" });
      }
    }
    return items;
  };

  // ------------------------------------------------------------------ dragging the target

  var drag = null;
  $("dhkin-app").addEventListener("pointerdown", function (event) {
    if (event.target !== $("dhkin-canvas") || !state.target) {
      return;
    }
    var rect = $("dhkin-canvas").getBoundingClientRect();
    var x = event.clientX - rect.left, y = event.clientY - rect.top;
    var hit = -1, best = 14;
    handles().forEach(function (tip, j) {
      var p = api.project(tip);
      if (p) {
        var distance = Math.hypot(p[0] - x, p[1] - y);
        if (distance < best) {
          best = distance;
          hit = j;
        }
      }
    });
    if (hit < 0) {
      return; // the viewer's orbit and pan
    }
    event.stopPropagation();
    event.preventDefault();
    drag = { axis: hit, x: event.clientX, y: event.clientY };
  }, true);

  window.addEventListener("pointermove", function (event) {
    if (!drag) {
      return;
    }
    var dx = event.clientX - drag.x, dy = event.clientY - drag.y;
    drag.x = event.clientX;
    drag.y = event.clientY;
    var o = origin(state.target), L = targetLength(), u = column(state.target, drag.axis);
    var p0 = api.project(o), p1 = api.project(add(o, u, L));
    if (!p0 || !p1) {
      return;
    }
    var sx = p1[0] - p0[0], sy = p1[1] - p0[1], length = Math.max(1, Math.hypot(sx, sy));
    var mode = document.querySelector('input[name="pg-drag"]:checked').value;
    if (mode === "move") {
      var along = (dx * sx + dy * sy) / (length * length) * L;
      state.target = translated(state.target, u, along);
    } else {
      state.target = turned(state.target, drag.axis, 0.01 * (dx * -sy + dy * sx) / length);
    }
    api.redraw();
    requestSolve();
  });
  window.addEventListener("pointerup", function () { drag = null; });

  function translated(T, u, distance) {
    var next = T.slice();
    next[3] += distance * u[0];
    next[7] += distance * u[1];
    next[11] += distance * u[2];
    return next;
  }

  /* T times a rotation by angle about its own axis j (x, y or z). */
  function turned(T, j, angle) {
    var next = T.slice(), k1 = (j + 1) % 3, k2 = (j + 2) % 3, c = Math.cos(angle), s = Math.sin(angle);
    for (var r = 0; r < 3; r++) {
      var u = T[4 * r + k1], v = T[4 * r + k2];
      next[4 * r + k1] = c * u + s * v;
      next[4 * r + k2] = -s * u + c * v;
    }
    return next;
  }

  // ------------------------------------------------------------------ derivation

  /* The derivation (SymPy, seconds for six joints) waits until the edits pause, so that it
   * never competes with the redraw of the arm and its solutions. */
  var DERIVATION_DELAY = 700;
  var derivationTimer = null, derivationCount = 0;

  function scheduleDerivation() {
    state.deriving = true;
    clearTimeout(derivationTimer);
    derivationTimer = setTimeout(loadDerivation, DERIVATION_DELAY);
  }

  function tex(source, element) {
    if (window.katex) {
      window.katex.render(source, element, { displayMode: true, output: "mathml", throwOnError: false });
    } else {
      element.textContent = source;
    }
  }

  function loadDerivation() {
    var ticket = ++derivationCount;
    if (inflight || dirty) {
      derivationTimer = setTimeout(loadDerivation, DERIVATION_DELAY); // after the table's check
      return;
    }
    if (!state.lastOutcome.ok) {
      $("pg-derivation-status").textContent = "(the table has an error: the derivation waits)";
      state.deriving = false;
      return;
    }
    state.deriving = true;
    $("pg-derivation-status").textContent = "deriving…";
    post("/api/derivation", { robot: spec(), constants: $("pg-constants").value }).then(function (out) {
      if (ticket !== derivationCount) {
        return;
      }
      var box = $("pg-derivation");
      box.textContent = "";
      var modified = out.convention === "modified";
      var formula = modified
        ? "A_i = \\mathrm{Rot}_{x,\\alpha_{i-1}}\\,\\mathrm{Trans}_{x,a_{i-1}}\\,\\mathrm{Rot}_{z,\\theta_i}\\,\\mathrm{Trans}_{z,d_i}"
        : "A_i = \\mathrm{Rot}_{z,\\theta_i}\\,\\mathrm{Trans}_{z,d_i}\\,\\mathrm{Trans}_{x,a_i}\\,\\mathrm{Rot}_{x,\\alpha_i}";
      var sources = [formula + (modified ? "\\quad\\text{(Craig)}" : "\\quad(3.10)")];
      out.A.forEach(function (matrix, i) { sources.push("A_{" + (i + 1) + "} = " + matrix); });
      var product = out.A.map(function (_, i) { return "A_{" + (i + 1) + "}"; }).join("\\,");
      sources.push("T_{" + out.A.length + "}^{0} = " + product + "\\quad(3.3)");
      sources.push(out.T);
      sources.forEach(function (source) {
        var div = document.createElement("div");
        div.className = "pg-eq";
        div.setAttribute("data-tex", source);
        tex(source, div);
        box.appendChild(div);
      });
      var steps = $("pg-steps");
      steps.textContent = "";
      out.steps.forEach(function (step) {
        var li = document.createElement("li");
        li.textContent = step;
        steps.appendChild(li);
      });
      $("pg-derivation-status").textContent = "";
      state.deriving = false;
    }, function (error) {
      if (ticket === derivationCount) {
        $("pg-derivation-status").textContent = error && error.error ? error.error : String(error);
        state.deriving = false;
      }
    });
  }

  // ------------------------------------------------------------------ loading tables

  function homeOf(table) {
    return table.rows.map(function (_, i) {
      var limit = table.qlim ? table.qlim[i] : null;
      var low = limit && limit[0] !== null ? limit[0] : -Infinity;
      var high = limit && limit[1] !== null ? limit[1] : Infinity;
      return Math.min(Math.max(0, low), high);
    });
  }

  function poseOf(table, q) {
    var model = K.prepare({
      table: table.rows, kinds: table.kinds, convention: table.convention,
      base: table.base || K.identity(), tool: table.tool || K.identity(),
    });
    return K.fk(model, q);
  }

  /* Load a table given in radians and metres: the cells in the page's units, the target
   * the tool pose at home where the number of joints changes (or when asked). */
  function load(table, retarget) {
    var n = api.model.table.length;
    state.cells = cellsFromSpec(table, state.angleUnit !== "rad" || state.lengthUnit !== "m");
    state.convention = table.convention;
    $("pg-convention").value = table.convention;
    state.extra = { base: table.base, tool: table.tool, name: table.name };
    if (retarget || table.rows.length !== n) {
      state.resetJoints = true;
      state.target = poseOf(table, homeOf(table));
    }
    renderTable();
    scheduleDerivation();
    return requestSolve();
  }

  function checkedRows(rows, kinds, convention) {
    if (!Array.isArray(rows) || rows.length === 0) {
      throw new Error("dhkin.setTable: `rows` must be a non-empty list of [a, alpha, d, theta].");
    }
    rows.forEach(function (row, i) {
      if (!Array.isArray(row) || row.length !== 4) {
        throw new Error("dhkin.setTable: row " + (i + 1) + " must be [a, alpha, d, theta], got " + JSON.stringify(row) + ".");
      }
    });
    kinds = kinds === undefined ? rows.map(function () { return "R"; }).join("") : kinds;
    if (typeof kinds !== "string" || kinds.length !== rows.length || !/^[RP]*$/.test(kinds)) {
      throw new Error("dhkin.setTable: `kinds` must be one letter R or P per row, got " + JSON.stringify(kinds) + ".");
    }
    convention = convention === undefined ? "standard" : convention;
    if (convention !== "standard" && convention !== "modified") {
      throw new Error("dhkin.setTable: `convention` must be 'standard' or 'modified', got " + JSON.stringify(convention) + ".");
    }
    return { rows: rows, kinds: kinds, convention: convention, qlim: null };
  }

  // ------------------------------------------------------------------ public API

  api.setTable = function (rows, kinds, convention) {
    return load(checkedRows(rows, kinds, convention), false);
  };
  api.setTarget = function (pose) {
    if (!pose || pose.length !== 16 || !Array.prototype.every.call(pose, function (v) { return isFinite(Number(v)) && v !== null; })) {
      throw new Error("dhkin.setTarget: expected 16 finite numbers (a 4x4 pose, row-major), got " + JSON.stringify(pose) + ".");
    }
    state.target = Array.prototype.map.call(pose, Number);
    return requestSolve();
  };
  api.getTarget = function () { return state.target ? state.target.slice() : null; };
  api.getSolutions = function () {
    return state.answer ? state.answer.solutions.map(function (s) {
      return { q: s.q.slice(), branch: s.branch, error: s.error, withinLimits: s.withinLimits };
    }) : [];
  };
  api.getStatus = function () { return $("pg-ik-status").textContent; };
  api.choose = choose;
  /* A promise of the last answer's outcome, once no request is waiting or in flight. */
  api.idle = function () {
    return new Promise(function (resolve) {
      idlers.push(resolve);
      pump();
    });
  };
  api.lastTiming = function () { return state.timing; };
  /* What the page is still waiting for: an IK answer, the derivation. */
  api.busy = function () { return { solving: inflight || dirty, deriving: Boolean(state.deriving) }; };

  // ------------------------------------------------------------------ controls

  var presetSelect = $("pg-preset");
  var current = document.createElement("option");
  current.value = "";
  current.textContent = start.spec.name ? start.spec.name + " (started with)" : "(started with)";
  presetSelect.appendChild(current);
  start.presets.forEach(function (preset) {
    var option = document.createElement("option");
    option.value = preset.name;
    option.textContent = preset.label;
    presetSelect.appendChild(option);
  });
  presetSelect.addEventListener("change", function () {
    var name = presetSelect.value;
    var chosen = name ? post("/api/preset", { name: name }) : Promise.resolve(start.spec);
    chosen.then(function (table) {
      state.resetView = true;
      load(table, true);
    }, showTableError);
  });
  $("pg-convention").addEventListener("change", function () {
    state.convention = $("pg-convention").value;
    renderTable();
    edited();
  });
  ["pg-angle-unit", "pg-length-unit"].forEach(function (id) {
    $(id).addEventListener("change", function () {
      convertUnits($("pg-angle-unit").value, $("pg-length-unit").value);
      renderTable();
      edited();
    });
  });
  $("pg-add-row").addEventListener("click", function () {
    state.cells.push({ kind: "R", name: null, a: "0", alpha: "0", d: "0", theta: "0", low: "", high: "" });
    renderTable();
    edited(true);
  });
  $("pg-target-here").addEventListener("click", function () { api.setTarget(api.getPose()); });
  $("pg-ghosts").addEventListener("change", api.redraw);
  $("pg-show-parameters").addEventListener("change", api.redraw);
  $("pg-constants").addEventListener("change", loadDerivation);
  document.querySelectorAll("[data-export]").forEach(function (button) {
    button.addEventListener("click", function () {
      post("/api/export", { robot: spec(), format: button.getAttribute("data-export") }).then(function (file) {
        var link = document.createElement("a");
        link.href = URL.createObjectURL(new Blob([file.text], { type: file.mime }));
        link.download = file.filename;
        document.body.appendChild(link);
        link.click();
        link.remove();
      }, showTableError);
    });
  });

  state.cells = cellsFromSpec(start.spec, false);
  state.convention = start.spec.convention;
  $("pg-convention").value = state.convention;
  state.extra = { base: start.spec.base, tool: start.spec.tool, name: start.spec.name };
  state.appliedKey = JSON.stringify(spec());
  state.target = api.getPose();
  renderTable();
  loadDerivation();
  requestSolve();
})();
