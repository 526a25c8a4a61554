/* clik_pin replay page.
 *
 * Unpacks the recorded meshcat scene (one gzip stream: each mesh once, then the
 * commands), frames the camera on the run, draws the growing end-effector traces as
 * tubes and keeps the legend, the time readout and the error plot in step with the
 * animation. Everything is in this one file; nothing is loaded from the network.
 *
 * URL fragment: "#t=1.5" opens paused at 1.5 s; "&hide=arms" hides the arms (traces,
 * markers and paths stay).
 *
 * A task stack's run (run.tasks) has a trace, a legend line and error curves per task, each
 * in the task's colour; a run of one task has one of each in the run's colour.
 */
(function () {
  "use strict";

  var THREE = MeshCat.THREE;
  var BLOB_PREFIX = "clik-pin-blob:";
  var TUBE_SIDES = 8;
  var TICK_MS = 20;  // the page clock's period [ms]
  var GHOST_TRACE_OPACITY = 0.55;
  var SVG = "http://www.w3.org/2000/svg";

  var data = JSON.parse(document.getElementById("clik-pin-data").textContent);
  var manifest = JSON.parse(document.getElementById("clik-pin-manifest").textContent);
  var pane = document.getElementById("meshcat-pane");
  var viewer = new MeshCat.Viewer(pane);
  window.viewer = viewer;

  // meshcat sizes its canvas to the window height; the page's 3-D pane is shorter.
  var meshcatPaneSize = viewer.set_3d_pane_size;
  viewer.set_3d_pane_size = function (w, h) {
    meshcatPaneSize.call(viewer, w === undefined ? pane.clientWidth : w,
                         h === undefined ? pane.clientHeight : h);
  };
  viewer.set_3d_pane_size();

  // ---- the scene: meshes once, then meshcat's commands --------------------------------

  function base64Bytes(text) {
    var raw = atob(text);
    var bytes = new Uint8Array(raw.length);
    for (var i = 0; i < raw.length; i++) { bytes[i] = raw.charCodeAt(i); }
    return bytes;
  }

  function gunzip(bytes) {
    if (typeof DecompressionStream === "undefined") {
      return Promise.reject(new Error("this browser cannot unpack the page (no DecompressionStream); " +
                                      "open it in a current Chromium, Firefox or Safari"));
    }
    var stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("gzip"));
    return new Response(stream).arrayBuffer().then(function (buffer) { return new Uint8Array(buffer); });
  }

  function loadScene(stream) {
    var offset = 0;
    var decoder = new TextDecoder();
    var blobs = manifest.blobs.map(function (entry) {
      var bytes = stream.slice(offset, offset + entry[1]);
      offset += entry[1];
      return entry[0] === "text" ? decoder.decode(bytes) : bytes;
    });
    function reference(item) {
      var isRef = item && typeof item.data === "string" && item.data.indexOf(BLOB_PREFIX) === 0;
      return isRef ? parseInt(item.data.slice(BLOB_PREFIX.length), 10) : -1;
    }
    function resolve(item) {
      var i = reference(item);
      if (i >= 0) { item.data = blobs[i]; }
    }
    // Arms of the same robot share each parsed mesh: parsed once, uploaded to the GPU once.
    var parsed = {};
    function sharedMesh(json, geometry) {
      var materials = new THREE.ObjectLoader().parseMaterials(json.materials || [], {});
      var mesh = new THREE.Mesh(geometry, materials[json.object.material]);
      if (json.object.matrix) {
        mesh.matrix.fromArray(json.object.matrix);
        mesh.matrix.decompose(mesh.position, mesh.quaternion, mesh.scale);
      }
      mesh.castShadow = true;
      mesh.receiveShadow = true;
      return mesh;
    }
    var handle = viewer.handle_command.bind(viewer);
    viewer.handle_command = function (cmd) {
      if (cmd.type !== "set_object" || !cmd.object) { handle(cmd); return; }
      var geometries = cmd.object.geometries || [];
      var mesh = geometries.length === 1 && cmd.object.object && cmd.object.object.type === "Mesh" ?
        reference(geometries[0]) : -1;
      var path = cmd.path.split("/").filter(function (s) { return s; });
      if (mesh >= 0 && parsed[mesh]) {
        viewer.set_object(path, sharedMesh(cmd.object, parsed[mesh]));
        viewer.set_dirty();
        return;
      }
      geometries.forEach(resolve);
      resolve(cmd.object.object);
      handle(cmd);
      if (mesh >= 0) {
        var made = viewer.scene_tree.find(path.concat(["<object>"])).object;
        if (made && made.geometry) { parsed[mesh] = made.geometry; }
      }
    };
    manifest.commands.forEach(function (length) {
      viewer.handle_command_bytearray(stream.subarray(offset, offset + length));
      offset += length;
    });
  }

  function node(path) {
    return viewer.scene_tree.find(["meshcat"].concat(path.split("/").filter(function (s) { return s; })));
  }

  // ---- camera, ground, axes ------------------------------------------------------------

  // meshcat's camera sits in a frame rotated so that its y is the world's z:
  // world (x, y, z) is (x, z, -y) there.
  function cameraFrame(p) { return new THREE.Vector3(p[0], p[2], -p[1]); }

  function niceStep(x) {
    var p = Math.pow(10, Math.floor(Math.log10(x)));
    var m = x / p;
    return (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10) * p;
  }

  // Aim at the centre of the framed points from their view direction, as close as keeps
  // every point (with a margin for the meshes around it) inside the view.
  function frameCamera() {
    var f = data.framing;
    var camera = viewer.camera;
    camera.fov = 40;
    var aspect = pane.clientWidth / Math.max(1, pane.clientHeight);
    var tanV = Math.tan(camera.fov * Math.PI / 360);
    var tanH = tanV * aspect;
    var c = new THREE.Vector3().fromArray(f.center);
    var back = new THREE.Vector3().fromArray(f.direction).normalize();
    var right = new THREE.Vector3().crossVectors(new THREE.Vector3(0, 0, 1), back);
    if (right.length() < 1e-9) { right.set(0, 1, 0); }
    right.normalize();
    var up = new THREE.Vector3().crossVectors(back, right);
    var distance = 0;
    for (var i = 0; i + 2 < f.points.length; i += 3) {
      var p = new THREE.Vector3(f.points[i], f.points[i + 1], f.points[i + 2]).sub(c);
      var z = p.dot(back) + f.pad;
      distance = Math.max(distance, z + (Math.abs(p.dot(right)) + f.pad) / tanH,
                          z + (Math.abs(p.dot(up)) + f.pad) / tanV);
    }
    distance = 1.12 * Math.max(distance, 0.2 * f.radius);
    // Aim a little above the centre, so that the scene sits below the legend.
    var target = c.clone().add(up.clone().multiplyScalar(0.08 * distance * tanV));
    var eye = target.clone().add(back.multiplyScalar(distance));
    camera.position.copy(cameraFrame(eye.toArray()));
    camera.near = distance / 100;
    camera.far = 10 * (distance + f.radius);
    camera.updateProjectionMatrix();
    viewer.controls.target.copy(cameraFrame(target.toArray()));
    viewer.controls.update();
  }

  function drawGround() {
    var f = data.framing;
    var step = niceStep(f.radius / 4);
    var half = Math.ceil(2.5 * f.radius / step) * step;
    var grid = new THREE.GridHelper(2 * half, Math.round(2 * half / step), 0xb0b0b0, 0xdcdcdc);
    grid.rotateX(Math.PI / 2);
    grid.position.set(Math.round(f.center[0] / step) * step, Math.round(f.center[1] / step) * step, f.groundZ);
    viewer.set_object(["Grid"], grid);
    viewer.set_property(["Grid"], "visible", true);
    viewer.set_object(["Axes"], new THREE.AxesHelper(0.2 * f.radius));
    viewer.set_property(["Axes"], "visible", true);
  }

  // ---- ghosts and traces -----------------------------------------------------------------

  // A ghost is see-through, drawn after the opaque arm, writes no depth (so ghosts never
  // fight each other) and is pulled towards the camera in the depth test by about a
  // millimetre (so where it coincides with the opaque arm it wins every pixel): arms in the
  // same place blend instead of fighting over the depth buffer.
  function ghostMaterial(m) {
    m.transparent = true;
    m.depthWrite = false;
    m.polygonOffset = true;
    m.polygonOffsetFactor = -2;
    m.polygonOffsetUnits = -64;
    m.needsUpdate = true;
  }

  function makeGhost(run) {
    node(run.arm).object.traverse(function (o) {
      if (!o.material) { return; }
      (Array.isArray(o.material) ? o.material : [o.material]).forEach(ghostMaterial);
      o.renderOrder = 10;
    });
  }

  function tubeGeometry(p, radius) {
    var n = p.length / 3;
    var positions = new Float32Array(n * TUBE_SIDES * 3);
    var normals = new Float32Array(n * TUBE_SIDES * 3);
    var IndexArray = n * TUBE_SIDES < 65536 ? Uint16Array : Uint32Array;
    var index = new IndexArray(Math.max(0, n - 1) * TUBE_SIDES * 6);
    var point = function (i) { return new THREE.Vector3(p[3 * i], p[3 * i + 1], p[3 * i + 2]); };
    var tangent = new THREE.Vector3(1, 0, 0);
    var normal = null;
    for (var i = 0; i < n; i++) {
      var t = point(Math.min(n - 1, i + 1)).sub(point(Math.max(0, i - 1)));
      if (t.length() > 1e-12) { tangent = t.normalize(); }
      if (normal === null || Math.abs(normal.dot(tangent)) > 0.999) {
        normal = Math.abs(tangent.z) < 0.9 ? new THREE.Vector3(0, 0, 1) : new THREE.Vector3(1, 0, 0);
      }
      normal.sub(tangent.clone().multiplyScalar(normal.dot(tangent))).normalize();  // parallel transport
      var binormal = new THREE.Vector3().crossVectors(tangent, normal);
      var c = point(i);
      for (var j = 0; j < TUBE_SIDES; j++) {
        var a = 2 * Math.PI * j / TUBE_SIDES;
        var d = normal.clone().multiplyScalar(Math.cos(a)).add(binormal.clone().multiplyScalar(Math.sin(a)));
        var v = 3 * (i * TUBE_SIDES + j);
        positions[v] = c.x + radius * d.x; positions[v + 1] = c.y + radius * d.y; positions[v + 2] = c.z + radius * d.z;
        normals[v] = d.x; normals[v + 1] = d.y; normals[v + 2] = d.z;
      }
    }
    var w = 0;
    for (var s = 0; s + 1 < n; s++) {
      for (var k = 0; k < TUBE_SIDES; k++) {
        var a0 = s * TUBE_SIDES + k, b0 = s * TUBE_SIDES + (k + 1) % TUBE_SIDES;
        var a1 = a0 + TUBE_SIDES, b1 = b0 + TUBE_SIDES;
        index[w++] = a0; index[w++] = a1; index[w++] = b0;
        index[w++] = b0; index[w++] = a1; index[w++] = b1;
      }
    }
    var geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.BufferAttribute(positions, 3));
    geometry.setAttribute("normal", new THREE.BufferAttribute(normals, 3));
    geometry.setIndex(new THREE.BufferAttribute(index, 1));
    geometry.setDrawRange(0, 0);
    return geometry;
  }

  function traceTube(run, i, colorText, points, path) {
    var color = new THREE.Color(colorText);
    var radius = data.traceRadius * (run.ghost ? 1 + 0.45 * i : 1);
    var material = new THREE.MeshLambertMaterial({color: color, emissive: color.clone().multiplyScalar(0.35)});
    if (run.ghost) {
      material.opacity = GHOST_TRACE_OPACITY;
      ghostMaterial(material);
    }
    var mesh = new THREE.Mesh(tubeGeometry(points, radius), material);
    mesh.frustumCulled = false;
    if (run.ghost) { mesh.renderOrder = 10; }
    viewer.set_object(["meshcat"].concat(path), mesh);
    return mesh;
  }

  function drawTrace(run, i) {
    if (!run.tasks) {
      run.tube = traceTube(run, i, run.color, run.trace.p, ["clik_pin", run.name, "ee trace"]);
      return;
    }
    run.tasks.forEach(function (task) {
      if (task.trace) {
        task.tube = traceTube(run, i, task.color, task.trace.p,
                              task.node.split("/").filter(function (s) { return s; }).concat(["trace"]));
      }
    });
  }

  // The error curves of a run: one per task and unit for a stack, else the run's one.
  function curvesOf(run) {
    if (!run.curves) {
      run.curves = [];
      if (run.tasks) {
        run.tasks.forEach(function (task) {
          task.curves.forEach(function (curve) {
            curve.color = task.color;
            curve.label = task.name;
            run.curves.push(curve);
          });
        });
      } else {
        run.curves.push({plot: run.plot, color: run.color, unit: data.errorUnit, label: run.name});
      }
    }
    return run.curves;
  }

  function allCurves() {
    var out = [];
    data.runs.forEach(function (run) { out = out.concat(curvesOf(run)); });
    return out;
  }

  // ---- time ------------------------------------------------------------------------------

  // Index of the last sample at or before time t in the sorted array ts (-1 if none).
  function lastAtOrBefore(ts, t) {
    var lo = 0, hi = ts.length - 1, found = -1;
    while (lo <= hi) {
      var mid = (lo + hi) >> 1;
      if (ts[mid] <= t + 1e-9) { found = mid; lo = mid + 1; } else { hi = mid - 1; }
    }
    return found;
  }

  function fmt(x, digits) {
    if (x === null || x === undefined || !isFinite(x)) { return "–"; }
    if (x !== 0 && (Math.abs(x) < 1e-3 || Math.abs(x) >= 1e4)) { return x.toExponential(digits - 1); }
    return x.toPrecision(digits);
  }

  var state = {t: 0, playing: false, last: null, log: true};

  function errorAt(run, t) {  // run: anything with a plot (a run or a curve)
    var i = lastAtOrBefore(run.plot.t, t);
    return i < 0 ? null : run.plot.e[i];
  }

  function taskErrors(task, t) {
    return task.curves.map(function (curve) {
      return fmt(errorAt(curve, t), 3) + (curve.unit ? " " + curve.unit : "");
    }).join(", ");
  }

  function stepAt(run, t) {
    var dt = run.steps > 0 ? run.duration / run.steps : 1;
    return Math.min(run.steps, Math.floor(t / dt + 1e-6));
  }

  function showTime(t) {
    var first = data.runs[0];
    document.getElementById("clik-time").textContent =
      "t = " + t.toFixed(3) + " s  ·  k = " + stepAt(first, t) + " / " + first.steps;
    var grow = function (tube, trace) {
      var count = lastAtOrBefore(trace.t, t) + 1;
      tube.geometry.setDrawRange(0, Math.max(0, count - 1) * TUBE_SIDES * 6);
    };
    data.runs.forEach(function (run) {
      if (run.tube) { grow(run.tube, run.trace); }
      (run.tasks || []).forEach(function (task) {
        if (task.tube) { grow(task.tube, task.trace); }
        task.errorCell.textContent = "‖e‖ = " + taskErrors(task, t);
      });
      if (run.errorCell) {
        run.errorCell.textContent = "‖e‖ = " + fmt(errorAt(run, t), 3) + (data.errorUnit ? " " + data.errorUnit : "");
      }
    });
    moveCursor(t);
    viewer.set_dirty();
  }

  function setTime(t) {
    state.t = Math.max(0, Math.min(data.duration, t));
    viewer.animator.seek(state.t);
    viewer.animator.display_progress(state.t);
    showTime(state.t);
  }

  function setPlaying(playing) {
    if (playing && state.t >= data.duration) { state.t = 0; }
    state.playing = playing;
    state.last = null;
    document.getElementById("clik-play").textContent = playing ? "❚❚ pause" : "▶ play";
  }

  function tick(now) {
    if (state.playing) {
      if (state.last !== null) { setTime(state.t + (now - state.last) / 1000); }
      state.last = now;
      if (state.t >= data.duration) { setPlaying(false); }
    } else if (viewer.animator.playing) {  // played from meshcat's own panel
      state.t = viewer.animator.time;
      showTime(state.t);
    }
  }

  // ---- legend ------------------------------------------------------------------------------

  function element(tag, className, text) {
    var e = document.createElement(tag);
    if (className) { e.className = className; }
    if (text !== undefined) { e.textContent = text; }
    return e;
  }

  function buildLegend() {
    var legend = document.getElementById("clik-legend");
    data.runs.forEach(function (run) {
      var li = element("li");
      var swatch = element("span", "clik-swatch" + (run.ghost ? " clik-ghost" : ""));
      swatch.style.background = run.color;
      li.appendChild(swatch);
      var parts = [run.robot, run.method, run.solver];
      if (run.alpha !== null) { parts.push("α=" + run.alpha); }
      li.appendChild(element("span", "clik-label", parts.join(" · ") + " · "));
      var ok = run.status === "ok";
      li.appendChild(element("span", "clik-status " + (ok ? "clik-status-ok" : "clik-status-bad"), run.status));
      if (run.warnings.length) {
        var n = run.warnings.length;
        var w = element("span", "clik-warnings", " · " + n + " warning" + (n > 1 ? "s" : ""));
        w.title = run.warnings.map(function (x) {
          return x.kind + (x.k !== null ? " at k=" + x.k : "") + ": " + x.message;
        }).join("\n");
        li.appendChild(w);
      }
      if (!run.tasks) {
        run.errorCell = element("span", "clik-error", "");
        li.appendChild(element("span", null, " · "));
        li.appendChild(run.errorCell);
      } else {
        li.appendChild(element("span", null, " · " + run.tasks.length + " tasks"));
      }
      li.title = run.name + (run.ghost ? " (see-through)" : "") + "; click to hide or show";
      li.addEventListener("click", function () {
        run.hidden = !run.hidden;
        li.classList.toggle("clik-hidden", run.hidden);
        viewer.set_property(["meshcat", "clik_pin", run.name], "visible", !run.hidden);
      });
      legend.appendChild(li);
      (run.tasks || []).forEach(function (task) { legend.appendChild(taskLine(run, task)); });
    });
  }

  // A stack's task: name · kind · frame · level · weight · ‖e‖ now (final ‖e‖), per unit.
  function taskLine(run, task) {
    var li = element("li", "clik-task");
    var swatch = element("span", "clik-swatch" + (run.ghost ? " clik-ghost" : ""));
    swatch.style.background = task.color;
    li.appendChild(swatch);
    var parts = [task.name, task.kind, task.where, "level " + task.level, "w=" + task.weight].filter(Boolean);
    li.appendChild(element("span", "clik-label", parts.join(" · ") + " · "));
    task.errorCell = element("span", "clik-error", "");
    li.appendChild(task.errorCell);
    var finals = Object.keys(task.final).map(function (unit) {
      return fmt(task.final[unit], 3) + (unit ? " " + unit : "");
    });
    li.appendChild(element("span", "clik-final", " (final " + finals.join(", ") + ")"));
    li.title = run.name + ": task " + task.name + "; click to hide or show its paths";
    li.addEventListener("click", function (event) {
      event.stopPropagation();
      task.hidden = !task.hidden;
      li.classList.toggle("clik-hidden", task.hidden);
      viewer.set_property(["meshcat"].concat(task.node.split("/")), "visible", !task.hidden);
    });
    return li;
  }

  function showArms(visible) {
    document.getElementById("clik-arms").checked = visible;
    data.runs.forEach(function (run) {
      viewer.set_property(["meshcat"].concat(run.arm.split("/")), "visible", visible);
    });
  }

  // ---- error plot (inline SVG) --------------------------------------------------------------

  var plot = {};

  function svg(tag, attrs, parent) {
    var e = document.createElementNS(SVG, tag);
    Object.keys(attrs).forEach(function (k) { e.setAttribute(k, attrs[k]); });
    if (parent) { parent.appendChild(e); }
    return e;
  }

  function yRange(log) {
    var values = [];
    allCurves().forEach(function (curve) {
      curve.plot.e.forEach(function (e) { if (e !== null && isFinite(e) && (!log || e > 0)) { values.push(e); } });
    });
    if (!values.length) { return log ? [1e-6, 1] : [0, 1]; }
    var lo = Math.min.apply(null, values), hi = Math.max.apply(null, values);
    if (log) {
      var a = Math.floor(Math.log10(lo)), b = Math.ceil(Math.log10(hi));
      if (b === a) { b = a + 1; }
      a = Math.max(a, b - 12);
      return [Math.pow(10, a), Math.pow(10, b)];
    }
    var step = niceStep((hi > 0 ? hi : 1) / 4);
    return [0, Math.ceil(hi / step) * step || 1];
  }

  function renderPlot() {
    var box = document.getElementById("clik-plot");
    while (box.firstChild) { box.removeChild(box.firstChild); }
    var W = Math.max(200, box.clientWidth), H = Math.max(80, box.clientHeight);
    var marked = data.runs.some(function (run) { return run.warnings.length || run.limited.length; });
    var L = 62, R = 40, T = 8, B = 18 + (marked ? 6 * data.runs.length + 4 : 0);
    var log = state.log;
    var range = yRange(log);
    var x = function (t) { return L + (W - L - R) * (data.duration > 0 ? t / data.duration : 0); };
    var y = function (e) {
      var u = log ? (Math.log10(Math.max(e, range[0])) - Math.log10(range[0])) /
                    (Math.log10(range[1]) - Math.log10(range[0]))
                  : (e - range[0]) / (range[1] - range[0]);
      return T + (H - T - B) * (1 - Math.max(0, Math.min(1, u)));
    };
    var root = svg("svg", {width: W, height: H, id: "clik-plot-svg"}, box);
    svg("rect", {x: L, y: T, width: W - L - R, height: H - T - B, fill: "#fff", stroke: "#bbb"}, root);
    // y ticks
    var ticks = [];
    if (log) {
      var a = Math.round(Math.log10(range[0])), b = Math.round(Math.log10(range[1]));
      var every = Math.max(1, Math.ceil((b - a) / 6));
      for (var d = a; d <= b; d += every) {
        ticks.push(Math.pow(10, d));
        if (b - a <= 2 && d < b) { ticks.push(2 * Math.pow(10, d), 5 * Math.pow(10, d)); }
      }
    } else {
      var step = niceStep(range[1] / 4);
      for (var v = 0; v <= range[1] + 1e-12; v += step) { ticks.push(v); }
    }
    ticks.forEach(function (v) {
      svg("line", {x1: L, x2: W - R, y1: y(v), y2: y(v), stroke: "#eee"}, root);
      var label = svg("text", {x: L - 4, y: y(v) + 4, "text-anchor": "end", "class": "clik-tick"}, root);
      label.textContent = log ? v.toExponential(0).replace("e+", "e") : fmt(v, 2);
    });
    var yMiddle = (T + H - B) / 2;
    var yLabel = svg("text", {x: 12, y: yMiddle, "text-anchor": "middle",
                              transform: "rotate(-90 12 " + yMiddle + ")"}, root);
    var units = [];
    allCurves().forEach(function (c) { if (c.unit && units.indexOf(c.unit) < 0) { units.push(c.unit); } });
    var mixed = units.length > 1;
    yLabel.textContent = "‖e‖" + (units.length ? " [" + units.join(mixed ? "; " : ", ") + (mixed ? " dashed" : "") + "]" : "");
    // x ticks
    var xStep = niceStep(Math.max(data.duration, 1e-9) / 8);
    for (var t = 0; t <= data.duration + 1e-9; t += xStep) {
      svg("line", {x1: x(t), x2: x(t), y1: H - B, y2: H - B + 3, stroke: "#999"}, root);
      var tl = svg("text", {x: x(t), y: H - 3, "text-anchor": "middle"}, root);
      tl.textContent = fmt(t, 3).replace(/\.?0+$/, "") || "0";
    }
    var xLabel = svg("text", {x: W - 4, y: H - 3, "text-anchor": "end"}, root);
    xLabel.textContent = "t [s]";
    // curves, limited spans and warnings
    data.runs.forEach(function (run, i) {
      curvesOf(run).forEach(function (curve) {
        var d = "", pen = "M";
        curve.plot.t.forEach(function (t, j) {
          var e = curve.plot.e[j];
          if (e === null || !isFinite(e) || (log && e <= 0)) { pen = "M"; return; }
          d += pen + x(t).toFixed(1) + "," + y(e).toFixed(1);
          pen = "L";
        });
        var dash = run.ghost && i > 0 ? (2 + 2 * i) + "," + 2 : mixed && curve.unit === "rad" ? "7,3" : "none";
        var path = svg("path", {d: d, fill: "none", stroke: curve.color, "stroke-width": 1.8,
                                "stroke-dasharray": dash, "class": "clik-curve",
                                "data-label": curve.label + (curve.unit ? " [" + curve.unit + "]" : "")}, root);
        svg("title", {}, path).textContent = run.name + ": " + curve.label + " ‖e‖" + (curve.unit ? " [" + curve.unit + "]" : "");
      });
      var row = H - B + 5 + 6 * i;
      run.limited.forEach(function (span) {
        var bar = svg("rect", {x: x(span[0]), y: row - 1.5, width: Math.max(1, x(span[1]) - x(span[0])),
                               height: 3, fill: run.color, opacity: 0.7, "class": "clik-limited"}, root);
        svg("title", {}, bar).textContent = run.name + ": limited from " + span[0] + " s to " + span[1] + " s";
      });
      run.warnings.forEach(function (w) {
        var cx = x(w.t);
        var mark = svg("path", {d: "M" + (cx - 4) + "," + (row - 4) + "L" + (cx + 4) + "," + (row - 4) + "L" + cx + "," + (row + 3) + "Z",
                                fill: run.color, stroke: w.kind === "stopped" ? "#c62828" : "#333",
                                "stroke-width": w.kind === "stopped" ? 1.5 : 0.6, "class": "clik-warning"}, root);
        svg("title", {}, mark).textContent = run.name + ": " + w.kind + (w.k !== null ? " at k=" + w.k : "") +
          " (t=" + w.t + " s): " + w.message;
      });
    });
    plot = {x: x, y: y, L: L, R: R, W: W, root: root};
    plot.cursor = svg("line", {id: "clik-cursor", x1: L, x2: L, y1: T, y2: H - B, stroke: "#222",
                               "stroke-width": 1.2}, root);
    plot.dots = [];
    data.runs.forEach(function (run) {
      curvesOf(run).forEach(function (curve) {
        plot.dots.push({run: run, curve: curve,
                        dot: svg("circle", {r: 3.5, cx: L, cy: H - B, fill: curve.color, stroke: "#222",
                                            "stroke-width": 0.6}, root)});
      });
    });
    moveCursor(state.t);
  }

  function moveCursor(t) {
    if (!plot.cursor) { return; }
    var cx = plot.x(t).toFixed(1);
    plot.cursor.setAttribute("x1", cx);
    plot.cursor.setAttribute("x2", cx);
    plot.cursor.setAttribute("data-t", t.toFixed(4));
    plot.dots.forEach(function (item) {
      var e = errorAt(item.curve, t);
      var dot = item.dot;
      var visible = e !== null && isFinite(e) && (!state.log || e > 0) && t <= item.run.duration + 1e-9;
      dot.setAttribute("visibility", visible ? "visible" : "hidden");
      if (visible) { dot.setAttribute("cx", cx); dot.setAttribute("cy", plot.y(e).toFixed(1)); }
    });
  }

  function seekFromPointer(event) {
    var rect = plot.root.getBoundingClientRect();
    var u = (event.clientX - rect.left - plot.L) / (plot.W - plot.L - plot.R);
    setTime(Math.max(0, Math.min(1, u)) * data.duration);
  }

  function wirePlot() {
    var box = document.getElementById("clik-plot");
    var dragging = false;
    box.addEventListener("mousedown", function (event) {
      dragging = true;
      setPlaying(false);
      seekFromPointer(event);
    });
    window.addEventListener("mousemove", function (event) { if (dragging) { seekFromPointer(event); } });
    window.addEventListener("mouseup", function () { dragging = false; });
    document.getElementById("clik-log").addEventListener("change", function (event) {
      state.log = event.target.checked;
      renderPlot();
    });
    document.getElementById("clik-arms").addEventListener("change", function (event) {
      showArms(event.target.checked);
    });
    document.getElementById("clik-play").addEventListener("click", function () { setPlaying(!state.playing); });
    // Space plays or pauses; the arrow keys step the first run one step back or forth.
    window.addEventListener("keydown", function (event) {
      if (event.target && /INPUT|BUTTON|TEXTAREA|SELECT/.test(event.target.tagName)) { return; }
      var first = data.runs[0];
      var dt = first.steps > 0 ? first.duration / first.steps : 0;
      if (event.key === " ") {
        setPlaying(!state.playing);
      } else if (event.key === "ArrowRight" || event.key === "ArrowLeft") {
        setPlaying(false);
        var k = stepAt(first, state.t) + (event.key === "ArrowRight" ? 1 : -1);
        setTime(Math.max(0, Math.min(first.steps, k)) * dt);
      } else {
        return;
      }
      event.preventDefault();
    });
    window.addEventListener("resize", renderPlot);
  }

  // ---- start -----------------------------------------------------------------------------------

  function fragment() {
    var out = {};
    window.location.hash.replace(/^#/, "").split("&").forEach(function (part) {
      var kv = part.split("=");
      if (kv[0]) { out[kv[0]] = kv.length > 1 ? decodeURIComponent(kv[1]) : ""; }
    });
    return out;
  }

  function applyFragment(first) {
    var f = fragment();
    if (f.t !== undefined && isFinite(parseFloat(f.t))) {
      setPlaying(false);
      setTime(parseFloat(f.t));
    } else if (first) {
      setTime(0);
      setPlaying(data.play);
    }
    if (f.hide === "arms") { showArms(false); }
  }

  function startPage() {
    viewer.animator.pause();  // the page's own clock drives the animation
    data.runs.forEach(function (run) {
      run.duration = run.plot.t.length ? run.plot.t[run.plot.t.length - 1] : 0;
    });
    frameCamera();
    drawGround();
    data.runs.forEach(function (run, i) {
      if (run.ghost) { makeGhost(run); }
      drawTrace(run, i);
    });
    buildLegend();
    renderPlot();
    wirePlot();
    applyFragment(true);
    window.addEventListener("hashchange", function () { applyFragment(false); });
    // A timer, not requestAnimationFrame, drives the clock: timers follow a headless
    // browser's virtual time, so a page given 3 s of it has played 3 s minus its loading.
    setInterval(function () { tick(performance.now()); }, TICK_MS);
  }

  function startBarePage() {
    document.getElementById("clik-overlay").style.display = "none";
    document.getElementById("clik-bottom").style.display = "none";
    viewer.set_3d_pane_size();
    var seek = function () {
      var f = fragment();
      if (f.t !== undefined && viewer.animator) {
        viewer.animator.pause();
        viewer.animator.seek(parseFloat(f.t));
        viewer.animator.display_progress(parseFloat(f.t));
      }
    };
    seek();
    window.addEventListener("hashchange", seek);
  }

  window.clikPin = {data: data, viewer: viewer, setTime: setTime, setPlaying: setPlaying, state: state};

  gunzip(base64Bytes(document.getElementById("clik-pin-payload").textContent.trim()))
    .then(function (stream) {
      loadScene(stream);
      if (data) { startPage(); } else { startBarePage(); }
      document.body.setAttribute("data-clik-pin-ready", "1");
    })
    .catch(function (error) {
      document.getElementById("clik-time").textContent = "";
      document.getElementById("clik-message").textContent = "the replay could not be shown: " + error.message;
      document.body.setAttribute("data-clik-pin-ready", "error");
      throw error;
    });
})();
