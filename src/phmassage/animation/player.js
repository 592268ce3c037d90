/* phmassage animation player: a Canvas2D painter's-algorithm renderer of an AnimationScene.
   Self-contained (no library, no network).  Data: the JSON in <script id="phm-data">, written by
   phmassage.animation.page.  Arrays are base64 little-endian float32 / uint32 / uint8.
   World frame: z up, metres.  Triangles are counter-clockwise seen from outside (back faces culled). */
(function () {
  "use strict";
  var body = document.body;
  window.addEventListener("error", function (e) {
    body.setAttribute("data-error", String(e.message || e));
  });

  function bytes(b64) {
    var s = atob(b64), u = new Uint8Array(s.length);
    for (var i = 0; i < s.length; i++) u[i] = s.charCodeAt(i);
    return u;
  }
  function f32(b64) { return new Float32Array(bytes(b64).buffer); }
  function u32(b64) { return new Uint32Array(bytes(b64).buffer); }

  var D = JSON.parse(document.getElementById("phm-data").textContent);
  var t = f32(D.t), N = t.length, K = D.n_tracks;
  var poses = f32(D.poses), contact = f32(D.contact_point), force = f32(D.force);
  var inContact = bytes(D.in_contact), fn = f32(D.normal_force);
  var meshes = D.meshes.map(function (m) {
    var v = f32(m.vertices);
    return { name: m.name, v: v, f: u32(m.faces), color: m.color, track: m.track,
             w: new Float32Array(v.length), s: new Float32Array(v.length) };
  });

  var canvas = document.getElementById("phm-canvas"), g = canvas.getContext("2d");
  var slider = document.getElementById("phm-slider"), playBtn = document.getElementById("phm-play");
  var speedSel = document.getElementById("phm-speed"), timeLbl = document.getElementById("phm-time");
  var loopBox = document.getElementById("phm-loop");
  slider.max = String(N - 1);

  var cam0 = D.camera, cam = {};
  function resetCamera() {
    cam.az = cam0.azimuth; cam.el = cam0.elevation; cam.dist = cam0.distance;
    cam.target = cam0.target.slice();
  }
  resetCamera();

  var W = 0, H = 0, dpr = 1;
  function resize() {
    dpr = window.devicePixelRatio || 1;
    var r = canvas.getBoundingClientRect();
    W = Math.max(1, Math.round(r.width)); H = Math.max(1, Math.round(r.height));
    canvas.width = Math.round(W * dpr); canvas.height = Math.round(H * dpr);
  }

  // camera basis: eye on a sphere around the target; forward f, right r, up u
  var eye = [0, 0, 0], fw = [0, 0, 0], rt = [0, 0, 0], up = [0, 0, 0], focal = 1;
  function basis() {
    var ce = Math.cos(cam.el), se = Math.sin(cam.el), ca = Math.cos(cam.az), sa = Math.sin(cam.az);
    var d = [ce * ca, ce * sa, se];
    for (var i = 0; i < 3; i++) { eye[i] = cam.target[i] + cam.dist * d[i]; fw[i] = -d[i]; }
    rt[0] = -sa; rt[1] = ca; rt[2] = 0;                   // fw × z, normalized
    up[0] = -se * ca; up[1] = -se * sa; up[2] = ce;       // rt × fw
    focal = 0.5 * H / Math.tan(0.5 * cam0.fov);
  }
  // view coordinates of a world point: [x right, y up, z depth]
  function view(x, y, z, out, o) {
    var dx = x - eye[0], dy = y - eye[1], dz = z - eye[2];
    out[o] = dx * rt[0] + dy * rt[1] + dz * rt[2];
    out[o + 1] = dx * up[0] + dy * up[1] + dz * up[2];
    out[o + 2] = dx * fw[0] + dy * fw[1] + dz * fw[2];
  }
  function screen(p) {  // world point -> [sx, sy, depth] in CSS pixels
    var o = [0, 0, 0];
    view(p[0], p[1], p[2], o, 0);
    var zc = Math.max(o[2], 1e-6);
    return [0.5 * W + focal * o[0] / zc, 0.5 * H - focal * o[1] / zc, o[2]];
  }

  var light = [0.35, -0.45, 0.82];
  (function () { var n = Math.hypot(light[0], light[1], light[2]); for (var i = 0; i < 3; i++) light[i] /= n; })();
  var polys = [];

  function drawFloor() {
    var z = D.floor, s = D.floor_half, c = cam0.target, step = D.floor_step;
    g.strokeStyle = "rgba(120,130,140,0.35)"; g.lineWidth = 1;
    g.beginPath();
    for (var a = -s; a <= s + 1e-9; a += step) {
      var p = screen([c[0] + a, c[1] - s, z]), q = screen([c[0] + a, c[1] + s, z]);
      if (p[2] > 0 && q[2] > 0) { g.moveTo(p[0], p[1]); g.lineTo(q[0], q[1]); }
      p = screen([c[0] - s, c[1] + a, z]); q = screen([c[0] + s, c[1] + a, z]);
      if (p[2] > 0 && q[2] > 0) { g.moveTo(p[0], p[1]); g.lineTo(q[0], q[1]); }
    }
    g.stroke();
  }

  function drawArrow(i) {
    var c = [contact[3 * i], contact[3 * i + 1], contact[3 * i + 2]];
    var f = [force[3 * i], force[3 * i + 1], force[3 * i + 2]], k = D.force_scale;
    var a = screen(c), b = screen([c[0] + k * f[0], c[1] + k * f[1], c[2] + k * f[2]]);
    var dx = b[0] - a[0], dy = b[1] - a[1], L = Math.hypot(dx, dy);
    g.fillStyle = "#1b1b1b"; g.beginPath(); g.arc(a[0], a[1], 4.5, 0, 2 * Math.PI); g.fill();
    g.fillStyle = "#ffd21f"; g.beginPath(); g.arc(a[0], a[1], 3, 0, 2 * Math.PI); g.fill();
    if (L < 2) return;
    var ux = dx / L, uy = dy / L, h = Math.min(12, 0.4 * L);
    g.strokeStyle = "#d62728"; g.fillStyle = "#d62728"; g.lineWidth = 3;
    g.beginPath(); g.moveTo(a[0], a[1]); g.lineTo(b[0] - ux * h, b[1] - uy * h); g.stroke();
    g.beginPath(); g.moveTo(b[0], b[1]);
    g.lineTo(b[0] - ux * h - uy * h * 0.45, b[1] - uy * h + ux * h * 0.45);
    g.lineTo(b[0] - ux * h + uy * h * 0.45, b[1] - uy * h - ux * h * 0.45);
    g.closePath(); g.fill();
  }

  function render(i) {
    basis();
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.fillStyle = "#f7f8fa"; g.fillRect(0, 0, W, H);
    drawFloor();
    polys.length = 0;
    for (var m = 0; m < meshes.length; m++) {
      var M = meshes[m], P = poses, o = 12 * (i * K + M.track), v = M.v, w = M.w, s = M.s;
      for (var j = 0; j < v.length; j += 3) {
        var x = v[j], y = v[j + 1], z = v[j + 2];
        var X = P[o] * x + P[o + 1] * y + P[o + 2] * z + P[o + 3];
        var Y = P[o + 4] * x + P[o + 5] * y + P[o + 6] * z + P[o + 7];
        var Z = P[o + 8] * x + P[o + 9] * y + P[o + 10] * z + P[o + 11];
        w[j] = X; w[j + 1] = Y; w[j + 2] = Z;
        view(X, Y, Z, s, j);
        var zc = s[j + 2];
        if (zc > 1e-6) { s[j] = 0.5 * W + focal * s[j] / zc; s[j + 1] = 0.5 * H - focal * s[j + 1] / zc; }
      }
      var f = M.f, col = M.color;
      for (var q = 0; q < f.length; q += 3) {
        var a = 3 * f[q], b = 3 * f[q + 1], c = 3 * f[q + 2];
        if (s[a + 2] <= 1e-6 || s[b + 2] <= 1e-6 || s[c + 2] <= 1e-6) continue;
        var area = (s[b] - s[a]) * (s[c + 1] - s[a + 1]) - (s[b + 1] - s[a + 1]) * (s[c] - s[a]);
        if (area >= 0) continue;  // screen y points down: outward CCW faces have negative area
        var e1x = w[b] - w[a], e1y = w[b + 1] - w[a + 1], e1z = w[b + 2] - w[a + 2];
        var e2x = w[c] - w[a], e2y = w[c + 1] - w[a + 1], e2z = w[c + 2] - w[a + 2];
        var nx = e1y * e2z - e1z * e2y, ny = e1z * e2x - e1x * e2z, nz = e1x * e2y - e1y * e2x;
        var nn = Math.hypot(nx, ny, nz) || 1;
        var lam = 0.42 + 0.58 * Math.abs((nx * light[0] + ny * light[1] + nz * light[2]) / nn);
        polys.push({ d: s[a + 2] + s[b + 2] + s[c + 2], s: s, a: a, b: b, c: c, opaque: col[3] >= 1,
                     fill: "rgba(" + Math.round(255 * col[0] * lam) + "," + Math.round(255 * col[1] * lam) +
                           "," + Math.round(255 * col[2] * lam) + "," + col[3] + ")" });
      }
    }
    polys.sort(function (p1, p2) { return p2.d - p1.d; });
    g.lineJoin = "round"; g.lineWidth = 0.6;
    for (var k = 0; k < polys.length; k++) {
      var p = polys[k], S = p.s;
      g.beginPath(); g.moveTo(S[p.a], S[p.a + 1]); g.lineTo(S[p.b], S[p.b + 1]); g.lineTo(S[p.c], S[p.c + 1]);
      g.closePath(); g.fillStyle = p.fill; g.fill();
      if (p.opaque) { g.strokeStyle = p.fill; g.stroke(); }  // hides the seams; not over glass
    }
    if (inContact[i]) drawArrow(i);
    hud(i);
  }

  function hud(i) {
    g.fillStyle = "#222"; g.font = "13px sans-serif"; g.textBaseline = "top";
    g.fillText(D.title, 10, 8);
    g.fillText("t = " + t[i].toFixed(3) + " s   " + (inContact[i] ? "contact" : "separated") +
               "   f_n = " + fn[i].toFixed(2) + " N", 10, 26);
    g.fillStyle = "#d62728"; g.fillText("force on the head: " + D.force_legend, 10, 44);
    g.fillStyle = "#666";
    for (var n = 0; n < D.notes.length; n++) g.fillText(D.notes[n], 10, H - 18 - 16 * n);
    timeLbl.textContent = t[i].toFixed(3) + " / " + t[N - 1].toFixed(3) + " s  (frame " + (i + 1) + "/" + N + ")";
  }

  // ---------------------------------------------------------------- playback
  var frame = 0, simT = t[0], playing = D.autoplay, last = null;
  function indexAt(time) {  // last frame with t <= time
    var lo = 0, hi = N - 1;
    if (time >= t[hi]) return hi;
    while (hi - lo > 1) { var mid = (lo + hi) >> 1; if (t[mid] <= time) lo = mid; else hi = mid; }
    return lo;
  }
  function show(i) { frame = i; slider.value = String(i); render(i); }
  function setPlaying(p) { playing = p; playBtn.textContent = p ? "pause" : "play"; last = null; }
  function tick(now) {
    if (playing) {
      if (last !== null) {
        simT += (now - last) / 1000 * parseFloat(speedSel.value);
        if (simT > t[N - 1]) {
          if (loopBox.checked) simT = t[0]; else { simT = t[N - 1]; setPlaying(false); }
        }
        var i = indexAt(simT);
        if (i !== frame) show(i);
      }
      last = now;
    }
    window.requestAnimationFrame(tick);
  }
  playBtn.addEventListener("click", function () {
    if (!playing && frame === N - 1) simT = t[0];
    setPlaying(!playing);
  });
  slider.addEventListener("input", function () {
    setPlaying(false); var i = parseInt(slider.value, 10); simT = t[i]; show(i);
  });
  document.addEventListener("keydown", function (e) {
    if (e.key === " ") { e.preventDefault(); playBtn.click(); }
    else if (e.key === "ArrowRight" || e.key === "ArrowLeft") {
      setPlaying(false); var i = Math.min(N - 1, Math.max(0, frame + (e.key === "ArrowRight" ? 1 : -1)));
      simT = t[i]; show(i);
    }
  });
  // orbit (drag), pan (shift-drag or right button), zoom (wheel), reset (double click)
  var drag = null;
  canvas.addEventListener("contextmenu", function (e) { e.preventDefault(); });
  canvas.addEventListener("pointerdown", function (e) {
    drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2 };
    canvas.setPointerCapture(e.pointerId);
  });
  canvas.addEventListener("pointermove", function (e) {
    if (!drag) return;
    var dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX; drag.y = e.clientY;
    if (drag.pan) {
      var k = cam.dist / focal;
      for (var i = 0; i < 3; i++) cam.target[i] += k * (-dx * rt[i] + dy * up[i]);
    } else {
      cam.az -= dx * 0.008;
      cam.el = Math.max(-1.5, Math.min(1.5, cam.el + dy * 0.008));
    }
    render(frame);
  });
  canvas.addEventListener("pointerup", function () { drag = null; });
  canvas.addEventListener("wheel", function (e) {
    e.preventDefault(); cam.dist *= Math.exp(0.001 * e.deltaY); render(frame);
  }, { passive: false });
  canvas.addEventListener("dblclick", function () { resetCamera(); render(frame); });
  window.addEventListener("resize", function () { resize(); render(frame); });

  resize();
  // self-check: every kind of frame renders (first, middle, last), then start; "#t=2.5" in the
  // address starts paused at that time
  render(N - 1); render(N >> 1);
  var at = /t=([0-9.eE+-]+)/.exec(window.location.hash || "");
  if (at) { simT = parseFloat(at[1]); playing = false; }
  show(indexAt(simT));
  setPlaying(playing);
  body.setAttribute("data-frames", String(N));
  body.setAttribute("data-status", "ok");
  window.requestAnimationFrame(tick);
})();
