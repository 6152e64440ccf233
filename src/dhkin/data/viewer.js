/* dhkin viewer: the arm in 3D on a 2D canvas, joint sliders, the tool pose.
 *
 * Part of dhkin (MIT licence). No dependencies: a small painter's-algorithm
 * renderer (perspective projection, flat-shaded faces sorted by depth) is all a
 * serial arm needs, and it draws without WebGL. Reads the robot from the JSON of
 * the element #dhkin-model, the kinematics from kinematics.js, and defines
 * `window.dhkin` = { setJoints(q), getJoints(), getPose(), getFrames(), home(),
 * resetView(), setPath(rows, options), play(), pause() } for users and tests, and for
 * the playground (dhkin serve) setModel(model, q), project(p), redraw() and an optional
 * overlay(result) hook. Mouse: drag to orbit, shift-drag or right-drag to pan, wheel to
 * zoom, double-click to reset the view.
 */
(function () {
  "use strict";

  var K = window.dhkinKinematics;
  var model = K.prepare(JSON.parse(document.getElementById("dhkin-model").textContent));
  var n = model.table.length;
  var q = model.q.slice();
  var canvas = document.getElementById("dhkin-canvas");
  var context = canvas.getContext("2d");
  var sliders = [];
  var readouts = [];
  /* The sliders and readouts of joints 1..n in the page, each slider moving its joint. */
  function bindJoints() {
    sliders = [];
    readouts = [];
    for (var i = 0; i < n; i++) {
      sliders.push(document.querySelector('input[data-joint="' + (i + 1) + '"]'));
      readouts.push(document.querySelector('output[data-joint="' + (i + 1) + '"]'));
    }
    sliders.forEach(function (slider, i) {
      slider.addEventListener("input", function () {
        pause();
        q[i] = parseFloat(slider.value);
        update();
      });
    });
  }
  bindJoints();
  var showFrames = document.getElementById("dhkin-show-frames");
  var showLabels = document.getElementById("dhkin-show-labels");

  var COLORS = {
    x: "#d62728", y: "#2ca02c", z: "#1f77b4",
    link: "#4d4d4d", revolute: [230, 159, 0], prismatic: [86, 180, 233],
    grid: "#d9d9d9", tool: "#9467bd", trace: "#17becf",
  };

  // ------------------------------------------------------------------ camera

  var camera = {};

  function resetView() {
    camera.target = model.centre.slice();
    camera.azimuth = -Math.PI / 3;
    camera.elevation = Math.PI / 7;
    camera.distance = 2.7 * model.extent;
    draw();
  }

  function cameraBasis() {
    var ce = Math.cos(camera.elevation), se = Math.sin(camera.elevation);
    var ca = Math.cos(camera.azimuth), sa = Math.sin(camera.azimuth);
    var back = [ce * ca, ce * sa, se]; // from the target towards the eye
    var eye = [
      camera.target[0] + camera.distance * back[0],
      camera.target[1] + camera.distance * back[1],
      camera.target[2] + camera.distance * back[2],
    ];
    var right = [-sa, ca, 0];
    var up = [-se * ca, -se * sa, ce];
    return { eye: eye, right: right, up: up, forward: [-back[0], -back[1], -back[2]] };
  }

  function projector() {
    var basis = cameraBasis();
    var width = canvas.width, height = canvas.height;
    var focal = 0.5 * Math.min(width, height) / Math.tan(Math.PI / 10);
    return function (p) {
      var v = [p[0] - basis.eye[0], p[1] - basis.eye[1], p[2] - basis.eye[2]];
      var depth = dot(v, basis.forward);
      if (depth < 1e-6 * camera.distance) {
        return null;
      }
      return [
        width / 2 + focal * dot(v, basis.right) / depth,
        height / 2 - focal * dot(v, basis.up) / depth,
        depth,
      ];
    };
  }

  // ------------------------------------------------------------------ vectors

  function dot(u, v) { return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]; }
  function add(u, v, s) { return [u[0] + s * v[0], u[1] + s * v[1], u[2] + s * v[2]]; }
  function column(T, j) { return [T[j], T[4 + j], T[8 + j]]; }
  function origin(T) { return [T[3], T[7], T[11]]; }

  // ------------------------------------------------------------------ scene

  /* A solid along `axis` through `centre`: a cylinder (revolute) or a box (prismatic). */
  function solid(T, kind, centre, scale) {
    var x = column(T, 0), y = column(T, 1), z = column(T, 2);
    var faces = [];
    var sides = kind === "P" ? 4 : 18;
    var radius = (kind === "P" ? 0.06 : 0.05) * scale;
    var half = 0.08 * scale;
    var bottom = [], top = [];
    for (var k = 0; k < sides; k++) {
      var angle = 2 * Math.PI * (k + (kind === "P" ? 0.5 : 0)) / sides;
      var radial = add(add([0, 0, 0], x, radius * Math.cos(angle)), y, radius * Math.sin(angle));
      bottom.push(add(add(centre, radial, 1), z, -half));
      top.push(add(add(centre, radial, 1), z, half));
    }
    var color = kind === "P" ? COLORS.prismatic : COLORS.revolute;
    for (k = 0; k < sides; k++) {
      var next = (k + 1) % sides;
      var mid = (k + 0.5) / sides * 2 * Math.PI + (kind === "P" ? Math.PI / sides : 0);
      var normal = add(add([0, 0, 0], x, Math.cos(mid)), y, Math.sin(mid));
      faces.push({ type: "face", points: [bottom[k], bottom[next], top[next], top[k]], normal: normal, color: color });
    }
    faces.push({ type: "face", points: top.slice(), normal: z, color: color });
    faces.push({ type: "face", points: bottom.slice().reverse(), normal: [-z[0], -z[1], -z[2]], color: color });
    return faces;
  }

  function triad(T, length, labels, width) {
    var o = origin(T);
    var items = [];
    var colors = [COLORS.x, COLORS.y, COLORS.z];
    for (var j = 0; j < 3; j++) {
      var axis = column(T, j);
      var tip = add(o, axis, length);
      items.push({ type: "line", points: [o, tip], color: colors[j], width: width });
      if (labels) {
        items.push({ type: "text", points: [add(o, axis, 1.15 * length)], text: labels[j], color: colors[j] });
      }
    }
    return items;
  }

  function scene() {
    var result = K.forward(model, q);
    var frames = result.frames;
    var scale = model.scale;
    var items = [];
    // a ground grid in the world's xy-plane, under the arm
    var step = model.grid, count = 5;
    var gx = Math.round(model.centre[0] / step) * step, gy = Math.round(model.centre[1] / step) * step;
    for (var g = -count; g <= count; g++) {
      items.push({ type: "line", points: [[gx + g * step, gy - count * step, 0], [gx + g * step, gy + count * step, 0]], color: COLORS.grid, width: 1, back: true });
      items.push({ type: "line", points: [[gx - count * step, gy + g * step, 0], [gx + count * step, gy + g * step, 0]], color: COLORS.grid, width: 1, back: true });
    }
    // links: o_{i-1} -> o_{i-1} + d_i z_{i-1} -> o_i (standard; the second part is the
    // common normal x_i), or o_{i-1} -> o_{i-1} + a_{i-1} x_{i-1} -> o_i (modified)
    for (var i = 1; i <= n; i++) {
      var previous = frames[i - 1], current = frames[i];
      var corner = model.convention === "modified"
        ? add(origin(previous), column(previous, 0), model.table[i - 1][0])
        : add(origin(previous), column(previous, 2), result.d[i - 1]);
      items.push({ type: "line", points: [origin(previous), corner], color: COLORS.link, width: 5 });
      items.push({ type: "line", points: [corner, origin(current)], color: COLORS.link, width: 5 });
      // joint i moves about / along z_{i-1} (standard) or z_i (modified)
      var axisFrame = model.convention === "modified" ? current : previous;
      items = items.concat(solid(axisFrame, model.kinds.charAt(i - 1), origin(axisFrame), scale));
    }
    var tool = result.tool;
    if (model.hasTool) {
      items.push({ type: "line", points: [origin(frames[n]), origin(tool)], color: COLORS.tool, width: 3 });
    }
    var labels = showLabels.checked;
    if (showFrames.checked) {
      for (i = 0; i <= n; i++) {
        var names = ["x" + i, "y" + i, "z" + i];
        if (i === n && !model.hasTool) {
          names = ["x" + i + " \u2261 n", "y" + i + " \u2261 s", "z" + i + " \u2261 a"];
        }
        items = items.concat(triad(frames[i], 0.2 * scale, labels ? names : null, 2));
      }
    }
    if (model.hasTool || !showFrames.checked) {
      items = items.concat(triad(tool, 0.25 * scale, labels ? ["n", "s", "a"] : null, 3));
    }
    if (path) {
      // the tool's trace along the path, not joined across a break or a waypoint without a solution
      for (var k = 1; k < path.rows.length; k++) {
        if (path.tips[k - 1] && path.tips[k] && !path.breakAt[k]) {
          items.push({ type: "line", points: [path.tips[k - 1], path.tips[k]], color: COLORS.trace, width: 2 });
        }
      }
    }
    if (typeof window.dhkin.overlay === "function") {
      // more to draw (the playground's target, ghosts, DH parameters): the same item types
      items = items.concat(window.dhkin.overlay(result, { labels: labels, frames: showFrames.checked }));
    }
    return items;
  }

  // ------------------------------------------------------------------ drawing

  function shade(rgb, normal, forward) {
    var light = 0.35 + 0.65 * Math.abs(dot(normal, forward));
    return "rgb(" + Math.round(rgb[0] * light) + "," + Math.round(rgb[1] * light) + "," + Math.round(rgb[2] * light) + ")";
  }

  function draw() {
    if (!camera.target) {
      return;
    }
    var ratio = window.devicePixelRatio || 1;
    var width = Math.max(1, Math.round(canvas.clientWidth * ratio));
    var height = Math.max(1, Math.round(canvas.clientHeight * ratio));
    if (canvas.width !== width || canvas.height !== height) {
      canvas.width = width;
      canvas.height = height;
    }
    var project = projector();
    var forward = cameraBasis().forward;
    var drawn = [];
    scene().forEach(function (item) {
      var points = item.points.map(project);
      if (points.some(function (p) { return p === null; })) {
        return;
      }
      if (item.type === "face" && dot(item.normal, forward) > 0) {
        return; // back face
      }
      var depth = 0;
      points.forEach(function (p) { depth += p[2]; });
      depth /= points.length;
      if (item.type === "text") {
        depth -= 1e-3 * camera.distance; // labels in front of what they label
      }
      drawn.push({ item: item, points: points, depth: item.back ? Infinity : depth });
    });
    drawn.sort(function (u, v) { return v.depth - u.depth; });
    context.setTransform(1, 0, 0, 1, 0, 0);
    context.fillStyle = "#ffffff";
    context.fillRect(0, 0, width, height);
    context.lineCap = "round";
    context.lineJoin = "round";
    context.font = Math.round(13 * ratio) + "px sans-serif";
    context.textAlign = "center";
    context.textBaseline = "middle";
    drawn.forEach(function (entry) {
      var item = entry.item, points = entry.points;
      if (item.type === "line") {
        context.strokeStyle = item.color;
        context.lineWidth = item.width * ratio;
        context.beginPath();
        context.moveTo(points[0][0], points[0][1]);
        context.lineTo(points[1][0], points[1][1]);
        context.stroke();
      } else if (item.type === "face") {
        context.fillStyle = shade(item.color, item.normal, forward);
        context.strokeStyle = context.fillStyle;
        context.lineWidth = 0.5 * ratio;
        context.beginPath();
        context.moveTo(points[0][0], points[0][1]);
        for (var k = 1; k < points.length; k++) {
          context.lineTo(points[k][0], points[k][1]);
        }
        context.closePath();
        context.fill();
        context.stroke();
      } else {
        context.fillStyle = item.color;
        context.fillText(item.text, points[0][0], points[0][1]);
      }
    });
  }

  // ------------------------------------------------------------------ pose panel

  function show(element, value, digits) {
    var shown = Math.abs(value) < 0.5 * Math.pow(10, -digits) ? 0 : value; // no "-0.0000"
    element.textContent = shown.toFixed(digits);
    element.setAttribute("data-value", String(value));
  }

  function update() {
    var pose = K.fk(model, q);
    for (var r = 0; r < 4; r++) {
      for (var c = 0; c < 4; c++) {
        show(document.querySelector('#dhkin-pose td[data-row="' + r + '"][data-col="' + c + '"]'), pose[4 * r + c], 4);
      }
    }
    ["x", "y", "z"].forEach(function (name, k) {
      show(document.querySelector('#dhkin-position [data-name="' + name + '"]'), pose[4 * k + 3], 4);
    });
    var angles = K.zyz(pose);
    ["phi", "theta", "psi"].forEach(function (name, k) {
      show(document.querySelector('#dhkin-zyz [data-name="' + name + '"]'), angles[k], 4);
      show(document.querySelector('#dhkin-zyz [data-name="' + name + '-deg"]'), angles[k] * 180 / Math.PI, 2);
    });
    for (var i = 0; i < n; i++) {
      var text = model.kinds.charAt(i) === "P"
        ? q[i].toFixed(4) + " m"
        : q[i].toFixed(4) + " rad (" + (q[i] * 180 / Math.PI).toFixed(1) + "\u00b0)";
      readouts[i].textContent = text;
      readouts[i].setAttribute("data-value", String(q[i]));
    }
    draw();
  }

  // ------------------------------------------------------------------ joint path

  /* A joint path played in time: rows[k] is waypoint k's q (null: no solution); a break at
   * waypoint k lies between k - 1 and k. Between two solved waypoints with no break the joints
   * move linearly; elsewhere the arm stays at the last solved waypoint (the first, before it). */
  var path = null;
  var playing = false;
  var lastFrame = null;
  var controls = null;

  function pathControls() {
    var box = document.getElementById("dhkin-path");
    if (!box) {
      var panel = document.getElementById("dhkin-panel");
      if (!panel) {
        return null;
      }
      box = document.createElement("div");
      box.id = "dhkin-path";
      panel.appendChild(box);
    }
    if (!box.firstChild) {
      var element = function (tag, attributes, parent) {
        var made = document.createElement(tag);
        Object.keys(attributes).forEach(function (key) { made.setAttribute(key, attributes[key]); });
        parent.appendChild(made);
        return made;
      };
      element("h2", {}, box).textContent = "Path";
      var row = element("div", { class: "dhkin-controls" }, box);
      var button = element("button", { id: "dhkin-play", type: "button" }, row);
      button.textContent = "Play";
      element("output", { id: "dhkin-path-readout" }, row);
      var slider = element("input", { id: "dhkin-path-time", min: "0", max: "1", step: "0.001", value: "0",
        "aria-label": "time along the path [s]" }, box);
      slider.type = "range";
      element("p", { id: "dhkin-path-status", "data-state": "" }, box);
      button.addEventListener("click", function () {
        if (playing) { pause(); } else { play(); }
      });
      slider.addEventListener("input", function () {
        pause();
        seek(parseFloat(slider.value));
      });
    }
    box.hidden = false;
    return {
      button: document.getElementById("dhkin-play"),
      time: document.getElementById("dhkin-path-time"),
      readout: document.getElementById("dhkin-path-readout"),
      status: document.getElementById("dhkin-path-status"),
    };
  }

  function setPath(rows, options) {
    options = options || {};
    if (!Array.isArray(rows) || rows.length < 1) {
      throw new Error("dhkin.setPath: expected an array of waypoints (each " + n + " joint values or null), got " + rows + ".");
    }
    var count = rows.length;
    var clean = rows.map(function (row, k) {
      if (row === null || row === undefined) {
        return null;
      }
      if (row.length !== n) {
        throw new Error("dhkin.setPath: waypoint " + k + ": expected " + n + " joint values or null, got " + row.length + ".");
      }
      var values = Array.prototype.map.call(row, Number);
      var missing = values.filter(function (v) { return isNaN(v); }).length;
      if (missing === n) {
        return null;
      }
      for (var i = 0; i < n; i++) {
        if (!isFinite(values[i])) {
          throw new Error("dhkin.setPath: waypoint " + k + ": joint " + (i + 1) + " must be a finite number, got " + row[i] + ".");
        }
      }
      return values;
    });
    var duration = options.duration === undefined ? 5 : Number(options.duration);
    if (!(duration > 0 && isFinite(duration))) {
      throw new Error("dhkin.setPath: duration must be a positive number of seconds, got " + options.duration + ".");
    }
    var breakAt = [], reasons = [];
    (options.breaks || []).forEach(function (entry, j) {
      var k = entry[0];
      if (!(Number.isInteger(k) && k >= 0 && k < count)) {
        throw new Error("dhkin.setPath: break " + j + ": waypoint " + k + " is not among 0.." + (count - 1) + ".");
      }
      breakAt[k] = true;
      reasons[k] = (reasons[k] ? reasons[k] + "; " : "") + String(entry[1]);
    });
    var singular = options.singular || [];
    if (singular.length && singular.length !== count) {
      throw new Error("dhkin.setPath: singular must have one flag per waypoint (" + count + "), got " + singular.length + ".");
    }
    var held = [], cause = [], last = -1, k;
    for (k = 0; k < count; k++) {
      if (clean[k]) { last = k; }
      held[k] = last;
      // an unsolved waypoint is explained by the break that began its run of unsolved ones
      cause[k] = clean[k] ? undefined : (breakAt[k] ? reasons[k] : (k > 0 ? cause[k - 1] : undefined));
    }
    if (last < 0) {
      throw new Error("dhkin.setPath: no waypoint has a solution.");
    }
    for (k = 0; k < count && held[k] < 0; k++) {
      held[k] = held.find(function (h) { return h >= 0; }); // before the first solved waypoint
    }
    pause();
    path = {
      rows: clean, duration: duration, breakAt: breakAt, reasons: reasons, held: held, cause: cause,
      singular: singular.map(Boolean), time: 0,
      tips: clean.map(function (row) { return row ? origin(K.fk(model, row)) : null; }),
    };
    controls = pathControls();
    if (controls) {
      controls.time.max = String(duration);
      controls.time.step = String(duration / Math.max(1000, 4 * count));
    }
    seek(0);
  }

  /* The configuration at fractional waypoint s. */
  function configurationAt(s) {
    var rows = path.rows, last = rows.length - 1;
    var i = Math.min(Math.floor(s), last), f = s - i;
    if (f > 0 && i < last && rows[i] && rows[i + 1] && !path.breakAt[i + 1]) {
      return rows[i].map(function (v, j) { return v + f * (rows[i + 1][j] - v); });
    }
    return rows[path.held[i]].slice();
  }

  function seek(time) {
    if (!path) {
      throw new Error("dhkin: no joint path (call dhkin.setPath first).");
    }
    time = Math.max(0, Math.min(path.duration, Number(time) || 0));
    path.time = time;
    var last = path.rows.length - 1;
    var s = last * time / path.duration;
    var values = configurationAt(s);
    for (var i = 0; i < n; i++) {
      q[i] = values[i];
      sliders[i].value = String(values[i]);
    }
    update();
    var k = Math.round(s);
    var notes = [], state = "";
    if (path.singular[k]) { notes.push("singular"); state = "singular"; }
    if (!path.rows[k]) {
      var why = path.cause[k] !== undefined && !path.breakAt[k] ? ": " + path.cause[k] : "";
      notes.push("no solution (showing waypoint " + path.held[k] + ")" + why);
      state = "no-solution";
    }
    if (path.breakAt[k]) { notes.push("break: " + path.reasons[k]); state = "break"; }
    if (controls) {
      controls.time.value = String(time);
      controls.time.setAttribute("data-value", String(time));
      controls.readout.textContent = "waypoint " + k + " of " + last + ", t = " + time.toFixed(2) + " s / " + path.duration.toFixed(2) + " s";
      controls.readout.setAttribute("data-waypoint", String(k));
      controls.status.textContent = notes.length ? "waypoint " + k + ": " + notes.join("; ") : "";
      controls.status.setAttribute("data-state", state);
    }
  }

  function frame(now) {
    if (!playing) {
      return;
    }
    var time = lastFrame === null ? path.time : path.time + (now - lastFrame) / 1000;
    lastFrame = now;
    seek(time);
    if (path.time >= path.duration) {
      pause();
      return;
    }
    window.requestAnimationFrame(frame);
  }

  function play() {
    if (!path) {
      throw new Error("dhkin.play: no joint path (call dhkin.setPath first).");
    }
    if (path.time >= path.duration) {
      seek(0);
    }
    playing = true;
    lastFrame = null;
    if (controls) { controls.button.textContent = "Pause"; }
    window.requestAnimationFrame(frame);
  }

  function pause() {
    playing = false;
    if (controls) { controls.button.textContent = "Play"; }
  }

  // ------------------------------------------------------------------ public API

  function setJoints(values) {
    if (!values || values.length !== n) {
      throw new Error("dhkin.setJoints: expected " + n + " joint values, got " + (values ? values.length : values) + ".");
    }
    for (var i = 0; i < n; i++) {
      var value = Number(values[i]);
      if (!isFinite(value)) {
        throw new Error("dhkin.setJoints: joint " + (i + 1) + " must be a finite number, got " + values[i] + ".");
      }
      q[i] = value;
      sliders[i].value = String(value);
    }
    update();
  }

  window.dhkin = {
    model: model,
    setJoints: setJoints,
    getJoints: function () { return q.slice(); },
    getPose: function () { return K.fk(model, q); },
    getFrames: function () { return K.forward(model, q).frames; },
    home: function () { setJoints(model.q); },
    resetView: resetView,
    setPath: setPath,
    play: play,
    pause: pause,
    /* A new robot (the JSON of #dhkin-model) and joints, its sliders already in the page. */
    setModel: function (next, values) {
      Object.keys(model).forEach(function (key) { delete model[key]; });
      Object.assign(model, K.prepare(next));
      n = model.table.length;
      q = (values || model.q).slice();
      bindJoints();
      setJoints(q);
    },
    /* The canvas point, in CSS pixels, where world point p is drawn (null behind the eye). */
    project: function (p) {
      var point = projector()(p);
      var ratio = canvas.width / Math.max(1, canvas.clientWidth);
      return point && [point[0] / ratio, point[1] / ratio, point[2]];
    },
    redraw: draw,
  };

  // ------------------------------------------------------------------ events

  showFrames.addEventListener("change", draw);
  showLabels.addEventListener("change", draw);
  document.getElementById("dhkin-home").addEventListener("click", function () { window.dhkin.home(); });

  var drag = null;
  canvas.addEventListener("pointerdown", function (event) {
    drag = { x: event.clientX, y: event.clientY, pan: event.shiftKey || event.button === 2 };
    canvas.setPointerCapture(event.pointerId);
  });
  canvas.addEventListener("pointermove", function (event) {
    if (!drag) {
      return;
    }
    var dx = event.clientX - drag.x, dy = event.clientY - drag.y;
    drag.x = event.clientX;
    drag.y = event.clientY;
    if (drag.pan) {
      var basis = cameraBasis();
      var perPixel = 2 * camera.distance * Math.tan(Math.PI / 10) / Math.max(1, Math.min(canvas.clientWidth, canvas.clientHeight));
      camera.target = add(add(camera.target, basis.right, -dx * perPixel), basis.up, dy * perPixel);
    } else {
      camera.azimuth -= 0.01 * dx;
      camera.elevation = Math.max(-1.55, Math.min(1.55, camera.elevation + 0.01 * dy));
    }
    draw();
  });
  canvas.addEventListener("pointerup", function () { drag = null; });
  canvas.addEventListener("contextmenu", function (event) { event.preventDefault(); });
  canvas.addEventListener("wheel", function (event) {
    event.preventDefault();
    camera.distance *= Math.exp(0.001 * event.deltaY);
    draw();
  }, { passive: false });
  canvas.addEventListener("dblclick", resetView);
  window.addEventListener("resize", draw);

  resetView();
  setJoints(q);
  if (model.path) {
    setPath(model.path.q, model.path);
    setJoints(model.q); // an explicit initial q wins over the path's first waypoint
  }
})();
