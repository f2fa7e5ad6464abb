// flexkane replay: a small WebGL renderer for one run (no dependency, no network).
// The scene data (JSON, in the page) come from flexkane's Rust side: body poses per frame, the
// beam sections of flexible links (elastic displacement and rotation per station, body frame,
// from the library's modal kinematics), geometry as vertices and triangles. Strings from the
// data are put into the DOM with textContent only.
(function () {
  'use strict';
  var started = performance.now();
  var errors = [];
  var violations = 0;
  window.addEventListener('error', function (e) { errors.push(String(e.message)); });
  document.addEventListener('securitypolicyviolation', function () { violations += 1; });

  function $(id) { return document.getElementById(id); }
  function text(el, s) { el.textContent = s; }

  var S = JSON.parse($('scene').textContent);

  // ---- decoding -------------------------------------------------------------------------
  function bytes(s) {
    var bin = atob(s), u = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) u[i] = bin.charCodeAt(i);
    return u.buffer;
  }
  function f32(s) { return new Float32Array(bytes(s)); }
  function f64(s) { return new Float64Array(bytes(s)); }
  function u32(s) { return new Uint32Array(bytes(s)); }

  var times = f64(S.times);
  var nFrames = times.length;
  var nBodies = S.bodies.length;
  var poses = f32(S.poses);
  var sections = f32(S.sections);
  var ghostPoses = S.ghost ? f32(S.ghost.poses) : null;
  var ghostFrames = S.ghost ? S.ghost.frames : 0;

  // Flexible links: offsets of their stations in a frame's block of sections.
  var flexByBody = {};
  var secPerFrame = 0;
  S.flex.forEach(function (f) {
    f.offset = secPerFrame;
    secPerFrame += f.stations;
    flexByBody[f.body] = f;
  });

  // ---- small vector maths -----------------------------------------------------------------
  function qrot(q, v, out) { // q = [x, y, z, w], rotates v
    var x = q[0], y = q[1], z = q[2], w = q[3];
    var tx = 2 * (y * v[2] - z * v[1]), ty = 2 * (z * v[0] - x * v[2]), tz = 2 * (x * v[1] - y * v[0]);
    out[0] = v[0] + w * tx + (y * tz - z * ty);
    out[1] = v[1] + w * ty + (z * tx - x * tz);
    out[2] = v[2] + w * tz + (x * ty - y * tx);
    return out;
  }
  // exp of a rotation vector applied to v (Rodrigues).
  function rvrot(r, v, out) {
    var a = Math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    if (a < 1e-12) { out[0] = v[0]; out[1] = v[1]; out[2] = v[2]; return out; }
    var s = Math.sin(a / 2) / a;
    return qrot([r[0] * s, r[1] * s, r[2] * s, Math.cos(a / 2)], v, out);
  }
  function bodyPose(buf, frame, b) {
    var o = (frame * nBodies + b) * 7;
    return { p: [buf[o], buf[o + 1], buf[o + 2]], q: [buf[o + 3], buf[o + 4], buf[o + 5], buf[o + 6]] };
  }
  function poseMatrix(pose) {
    var q = pose.q, x = q[0], y = q[1], z = q[2], w = q[3];
    return new Float32Array([
      1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w), 0,
      2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w), 0,
      2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y), 0,
      pose.p[0], pose.p[1], pose.p[2], 1]);
  }
  var IDENTITY = new Float32Array([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]);
  function mul(a, b) {
    var o = new Float32Array(16);
    for (var c = 0; c < 4; c++) for (var r = 0; r < 4; r++) {
      var s = 0;
      for (var k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
      o[c * 4 + r] = s;
    }
    return o;
  }
  function perspective(fovy, aspect, near, far) {
    var f = 1 / Math.tan(fovy / 2), nf = 1 / (near - far);
    return new Float32Array([f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) * nf, -1, 0, 0, 2 * far * near * nf, 0]);
  }
  function lookAt(e, t, up) {
    var z = norm([e[0] - t[0], e[1] - t[1], e[2] - t[2]]);
    var x = norm(cross(up, z)), y = cross(z, x);
    return new Float32Array([x[0], y[0], z[0], 0, x[1], y[1], z[1], 0, x[2], y[2], z[2], 0,
      -dot(x, e), -dot(y, e), -dot(z, e), 1]);
  }
  function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
  function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  function norm(a) { var l = Math.sqrt(dot(a, a)) || 1; return [a[0] / l, a[1] / l, a[2] / l]; }

  // ---- flexible-link deformation --------------------------------------------------------
  // A body-frame point P with projection x on the neutral axis goes to
  // x0 + m d(x) + exp(m r(x)) (P - x0), x0 = origin + axis x, with d and r interpolated between
  // the two neighbouring stations; then to the world by the body's pose.
  function prepareFlex(f, pos) {
    var n = pos.length / 3, L = f.length, ns = f.stations, h = L / (ns - 1);
    var info = { i0: new Uint16Array(n), w: new Float32Array(n), x0: new Float32Array(3 * n), off: new Float32Array(3 * n) };
    for (var v = 0; v < n; v++) {
      var P = [pos[3 * v], pos[3 * v + 1], pos[3 * v + 2]];
      var x = (P[0] - f.origin[0]) * f.axis[0] + (P[1] - f.origin[1]) * f.axis[1] + (P[2] - f.origin[2]) * f.axis[2];
      x = Math.min(Math.max(x, 0), L);
      var i0 = Math.min(Math.floor(x / h), ns - 2);
      info.i0[v] = i0;
      info.w[v] = (x - i0 * h) / h;
      for (var c = 0; c < 3; c++) {
        var x0 = f.origin[c] + f.axis[c] * x;
        info.x0[3 * v + c] = x0;
        info.off[3 * v + c] = P[c] - x0;
      }
    }
    return info;
  }
  var tmpA = [0, 0, 0], tmpB = [0, 0, 0];
  function deformPoint(f, frame, i0, w, x0, off, mag, pose, out) {
    var base = (frame * secPerFrame + f.offset + i0) * 6, o1 = base + 6;
    var d = [0, 0, 0], r = [0, 0, 0];
    for (var c = 0; c < 3; c++) {
      d[c] = (1 - w) * sections[base + c] + w * sections[o1 + c];
      r[c] = mag * ((1 - w) * sections[base + 3 + c] + w * sections[o1 + 3 + c]);
    }
    rvrot(r, off, tmpA);
    tmpB[0] = x0[0] + mag * d[0] + tmpA[0];
    tmpB[1] = x0[1] + mag * d[1] + tmpA[1];
    tmpB[2] = x0[2] + mag * d[2] + tmpA[2];
    qrot(pose.q, tmpB, out);
    out[0] += pose.p[0]; out[1] += pose.p[1]; out[2] += pose.p[2];
    return out;
  }
  // The drawn tip of a flexible link (end of its neutral axis), world frame [m].
  function drawnTip(f, frame, mag) {
    var L = f.length, x0 = [f.origin[0] + f.axis[0] * L, f.origin[1] + f.axis[1] * L, f.origin[2] + f.axis[2] * L];
    return deformPoint(f, frame, f.stations - 2, 1, x0, [0, 0, 0], mag, bodyPose(poses, frame, f.body), [0, 0, 0]);
  }

  // ---- WebGL ----------------------------------------------------------------------------
  var canvas = $('view');
  var gl = canvas.getContext('webgl', { antialias: true, preserveDrawingBuffer: true });
  var uintExt = gl && gl.getExtension('OES_element_index_uint');
  var VS = 'attribute vec3 aPos; attribute vec3 aNrm; uniform mat4 uModel; uniform mat4 uViewProj;' +
    'varying vec3 vN; varying vec3 vW;' +
    'void main() { vec4 w = uModel * vec4(aPos, 1.0); vW = w.xyz; vN = (uModel * vec4(aNrm, 0.0)).xyz;' +
    ' gl_Position = uViewProj * w; }';
  var FS = 'precision mediump float; uniform vec4 uColor; uniform vec3 uEye; uniform float uLit;' +
    'varying vec3 vN; varying vec3 vW;' +
    'void main() { if (uLit < 0.5) { gl_FragColor = uColor; return; }' +
    ' vec3 n = normalize(vN); vec3 l = normalize(uEye - vW); float d = abs(dot(n, l));' +
    ' float k = max(dot(n, normalize(vec3(0.3, 0.2, 1.0))), 0.0);' +
    ' gl_FragColor = vec4(uColor.rgb * (0.32 + 0.55 * d + 0.18 * k), uColor.a); }';
  var prog, loc = {};
  function shader(type, src) {
    var s = gl.createShader(type);
    gl.shaderSource(s, src);
    gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
    return s;
  }
  if (gl) {
    prog = gl.createProgram();
    gl.attachShader(prog, shader(gl.VERTEX_SHADER, VS));
    gl.attachShader(prog, shader(gl.FRAGMENT_SHADER, FS));
    gl.linkProgram(prog);
    gl.useProgram(prog);
    ['aPos', 'aNrm'].forEach(function (a) { loc[a] = gl.getAttribLocation(prog, a); });
    ['uModel', 'uViewProj', 'uColor', 'uEye', 'uLit'].forEach(function (u) { loc[u] = gl.getUniformLocation(prog, u); });
    gl.enable(gl.DEPTH_TEST);
    gl.clearColor(0.957, 0.961, 0.969, 1);
  }

  function normals(pos, idx) {
    var n = new Float32Array(pos.length);
    for (var t = 0; t < idx.length; t += 3) {
      var a = 3 * idx[t], b = 3 * idx[t + 1], c = 3 * idx[t + 2];
      var ux = pos[b] - pos[a], uy = pos[b + 1] - pos[a + 1], uz = pos[b + 2] - pos[a + 2];
      var vx = pos[c] - pos[a], vy = pos[c + 1] - pos[a + 1], vz = pos[c + 2] - pos[a + 2];
      var nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
      n[a] += nx; n[a + 1] += ny; n[a + 2] += nz;
      n[b] += nx; n[b + 1] += ny; n[b + 2] += nz;
      n[c] += nx; n[c + 1] += ny; n[c + 2] += nz;
    }
    return n;
  }
  function makeMesh(pos, idx, dynamic) {
    var m = { pos: pos, idx: idx, count: idx.length };
    if (!gl) return m;
    var big = pos.length / 3 > 65535;
    if (big && !uintExt) { m.count = 0; return m; }
    m.type = big ? gl.UNSIGNED_INT : gl.UNSIGNED_SHORT;
    m.vb = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, m.vb);
    gl.bufferData(gl.ARRAY_BUFFER, pos, dynamic ? gl.DYNAMIC_DRAW : gl.STATIC_DRAW);
    m.nb = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, m.nb);
    gl.bufferData(gl.ARRAY_BUFFER, normals(pos, idx), dynamic ? gl.DYNAMIC_DRAW : gl.STATIC_DRAW);
    m.ib = gl.createBuffer();
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, m.ib);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, big ? idx : new Uint16Array(idx), gl.STATIC_DRAW);
    return m;
  }
  function updateMesh(m, pos) {
    m.pos = pos;
    if (!gl || !m.vb) return;
    gl.bindBuffer(gl.ARRAY_BUFFER, m.vb);
    gl.bufferSubData(gl.ARRAY_BUFFER, 0, pos);
    gl.bindBuffer(gl.ARRAY_BUFFER, m.nb);
    gl.bufferSubData(gl.ARRAY_BUFFER, 0, normals(pos, m.idx));
  }
  var drawnTriangles = 0;
  function drawMesh(m, model, color) {
    if (!gl || !m.count) return;
    gl.uniformMatrix4fv(loc.uModel, false, model);
    gl.uniform4fv(loc.uColor, color);
    gl.uniform1f(loc.uLit, 1);
    gl.bindBuffer(gl.ARRAY_BUFFER, m.vb);
    gl.enableVertexAttribArray(loc.aPos);
    gl.vertexAttribPointer(loc.aPos, 3, gl.FLOAT, false, 0, 0);
    gl.bindBuffer(gl.ARRAY_BUFFER, m.nb);
    gl.enableVertexAttribArray(loc.aNrm);
    gl.vertexAttribPointer(loc.aNrm, 3, gl.FLOAT, false, 0, 0);
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, m.ib);
    gl.drawElements(gl.TRIANGLES, m.count, m.type, 0);
    drawnTriangles += m.count / 3;
  }
  var lineBuf = gl ? gl.createBuffer() : null;
  function drawLines(pts, mode, color) {
    if (!gl || pts.length < 6) return;
    gl.uniformMatrix4fv(loc.uModel, false, IDENTITY);
    gl.uniform4fv(loc.uColor, color);
    gl.uniform1f(loc.uLit, 0);
    gl.bindBuffer(gl.ARRAY_BUFFER, lineBuf);
    gl.bufferData(gl.ARRAY_BUFFER, pts, gl.DYNAMIC_DRAW);
    gl.enableVertexAttribArray(loc.aPos);
    gl.vertexAttribPointer(loc.aPos, 3, gl.FLOAT, false, 0, 0);
    gl.disableVertexAttribArray(loc.aNrm);
    gl.vertexAttrib3f(loc.aNrm, 0, 0, 1);
    gl.drawArrays(mode, 0, pts.length / 3);
  }

  // ---- the scene ------------------------------------------------------------------------
  var parts = S.geometry.map(function (g) {
    var pos = f32(g.positions), idx = u32(g.indices);
    var f = flexByBody[g.body];
    var part = { body: g.body, link: g.link, color: g.color, rest: pos, flex: f || null };
    if (f) {
      part.info = prepareFlex(f, pos);
      part.world = new Float32Array(pos.length);
    }
    part.mesh = makeMesh(f ? part.world : pos, idx, !!f);
    return part;
  });
  var obstacles = S.obstacles.map(function (o) {
    return { name: o.name, plane: o.plane, mesh: makeMesh(f32(o.positions), u32(o.indices), false) };
  });
  var trail = S.reference ? f32(S.reference.points) : null;
  var marker = (function () { // a small octahedron for the reference's current point
    var p = new Float32Array([1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1]);
    var i = new Uint32Array([0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5]);
    return makeMesh(p, i, false);
  })();

  var contactsAt = {};
  S.collisions.forEach(function (c) { (contactsAt[c.frame] = contactsAt[c.frame] || []).push(c); });

  // Scene extent (all frames' body origins, frame 0 geometry) for the camera and the grid.
  var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  function grow(p) { for (var c = 0; c < 3; c++) { lo[c] = Math.min(lo[c], p[c]); hi[c] = Math.max(hi[c], p[c]); } }
  for (var k = 0; k < nFrames; k += Math.max(1, Math.floor(nFrames / 200))) {
    for (var b = 0; b < nBodies; b++) grow(bodyPose(poses, k, b).p);
  }
  parts.forEach(function (p) {
    var pose = bodyPose(poses, 0, p.body), out = [0, 0, 0];
    for (var v = 0; v < p.rest.length; v += 3 * Math.max(1, Math.floor(p.rest.length / 3000))) {
      grow(qrot(pose.q, [p.rest[v], p.rest[v + 1], p.rest[v + 2]], out).map(function (x, c) { return x + pose.p[c]; }));
    }
    if (p.flex) grow(drawnTip(p.flex, 0, 1));
  });
  var center = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
  var radius = Math.max(0.05, 0.5 * Math.sqrt(Math.pow(hi[0] - lo[0], 2) + Math.pow(hi[1] - lo[1], 2) + Math.pow(hi[2] - lo[2], 2)));
  var grid = (function () {
    var step = Math.pow(10, Math.floor(Math.log10(radius))) / 2, n = Math.ceil(1.4 * radius / step), pts = [];
    var z = Math.min(0, lo[2]), cx = Math.round(center[0] / step) * step, cy = Math.round(center[1] / step) * step;
    for (var i = -n; i <= n; i++) {
      pts.push(cx + i * step, cy - n * step, z, cx + i * step, cy + n * step, z);
      pts.push(cx - n * step, cy + i * step, z, cx + n * step, cy + i * step, z);
    }
    return new Float32Array(pts);
  })();
  var axes = new Float32Array([0, 0, 0, radius * 0.15, 0, 0, 0, 0, 0, 0, radius * 0.15, 0, 0, 0, 0, 0, 0, radius * 0.15]);

  var cam = {};
  function resetCamera() {
    cam.target = center.slice();
    cam.yaw = -Math.PI / 2 + 0.6;
    cam.pitch = 0.3;
    cam.dist = radius / Math.sin(0.4) * 0.8;
  }
  resetCamera();

  // ---- state and drawing ----------------------------------------------------------------
  var state = { frame: 0, playing: false, t: times[0], speed: 1, mag: 1 };
  var HIGHLIGHT = [0.86, 0.1, 0.15, 1];

  function render() {
    var frame = state.frame, mag = state.mag;
    drawnTriangles = 0;
    if (!gl) return;
    var w = canvas.clientWidth, h = canvas.clientHeight, dpr = window.devicePixelRatio || 1;
    if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
      canvas.width = Math.round(w * dpr); canvas.height = Math.round(h * dpr);
    }
    gl.viewport(0, 0, canvas.width, canvas.height);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    var cp = Math.cos(cam.pitch);
    var eye = [cam.target[0] + cam.dist * cp * Math.cos(cam.yaw), cam.target[1] + cam.dist * cp * Math.sin(cam.yaw),
      cam.target[2] + cam.dist * Math.sin(cam.pitch)];
    var vp = mul(perspective(0.8, canvas.width / Math.max(1, canvas.height), cam.dist / 200, cam.dist * 20),
      lookAt(eye, cam.target, [0, 0, 1]));
    gl.uniformMatrix4fv(loc.uViewProj, false, vp);
    gl.uniform3fv(loc.uEye, eye);
    gl.disable(gl.BLEND);
    gl.depthMask(true);
    drawLines(grid, gl.LINES, [0.8, 0.81, 0.84, 1]);
    drawLines(axes.subarray(0, 6), gl.LINES, [0.85, 0.2, 0.2, 1]);
    drawLines(axes.subarray(6, 12), gl.LINES, [0.2, 0.65, 0.2, 1]);
    drawLines(axes.subarray(12, 18), gl.LINES, [0.2, 0.3, 0.85, 1]);
    var hot = {};
    (contactsAt[frame] || []).forEach(function (c) { hot[c.a] = true; hot[c.b] = true; });
    parts.forEach(function (p) {
      var pose = bodyPose(poses, frame, p.body);
      var color = hot[p.link] ? HIGHLIGHT : p.color;
      if (p.flex) {
        var inf = p.info, out = [0, 0, 0], world = p.world;
        for (var v = 0; v < inf.w.length; v++) {
          deformPoint(p.flex, frame, inf.i0[v], inf.w[v], inf.x0.subarray(3 * v, 3 * v + 3),
            inf.off.subarray(3 * v, 3 * v + 3), mag, pose, out);
          world[3 * v] = out[0]; world[3 * v + 1] = out[1]; world[3 * v + 2] = out[2];
        }
        updateMesh(p.mesh, world);
        drawMesh(p.mesh, IDENTITY, color);
      } else {
        drawMesh(p.mesh, poseMatrix(pose), color);
      }
    });
    obstacles.forEach(function (o) {
      drawMesh(o.mesh, IDENTITY, hot[o.name] ? HIGHLIGHT : o.plane ? [0.86, 0.86, 0.83, 1] : [0.6, 0.52, 0.4, 1]);
    });
    if (trail && $('trail').checked) {
      drawLines(trail, gl.LINE_STRIP, [0.1, 0.45, 0.9, 1]);
      var tp = Math.min(frame, trail.length / 3 - 1), s = radius * 0.015;
      var m = new Float32Array([s, 0, 0, 0, 0, s, 0, 0, 0, 0, s, 0, trail[3 * tp], trail[3 * tp + 1], trail[3 * tp + 2], 1]);
      drawMesh(marker, m, [0.1, 0.45, 0.9, 1]);
    }
    if (ghostPoses && $('ghost').checked && frame < ghostFrames) {
      gl.enable(gl.BLEND);
      gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA);
      gl.depthMask(false);
      ghostParts.forEach(function (g) {
        drawMesh(g.mesh, poseMatrix(bodyPose(ghostPoses, frame, g.body)), [0.15, 0.4, 0.95, 0.33]);
      });
      gl.depthMask(true);
      gl.disable(gl.BLEND);
    }
  }
  // The ghost draws every part undeformed, rigidly with its body.
  var ghostParts = S.ghost ? parts.map(function (p) {
    return { body: p.body, mesh: p.flex ? makeMesh(p.rest, p.mesh.idx, false) : p.mesh };
  }) : [];

  // ---- the tip plot ---------------------------------------------------------------------
  var plot = $('plot'), pctx = plot.getContext('2d');
  var tips = S.tips.map(function (t) { return { link: t.link, yz: f32(t.yz) }; });
  var COLORS = ['#d9480f', '#1971c2', '#2f9e44', '#ae3ec9', '#e67700', '#0c8599'];
  function drawPlot() {
    var W = plot.width, H = plot.height, l = 46, r = 8, tp = 18, bt = 22;
    pctx.clearRect(0, 0, W, H);
    pctx.font = '11px sans-serif';
    pctx.fillStyle = '#333';
    if (!tips.length) { pctx.fillText('no flexible link: no tip deflection', 10, 20); return; }
    var ymax = 1e-9;
    tips.forEach(function (t) { for (var i = 0; i < t.yz.length; i++) ymax = Math.max(ymax, Math.abs(t.yz[i])); });
    var t0 = times[0], t1 = times[nFrames - 1] > t0 ? times[nFrames - 1] : t0 + 1;
    var X = function (t) { return l + (W - l - r) * (t - t0) / (t1 - t0); };
    var Y = function (y) { return tp + (H - tp - bt) * (0.5 - 0.5 * y / ymax); };
    pctx.strokeStyle = '#bbb'; pctx.lineWidth = 1;
    pctx.beginPath(); pctx.moveTo(l, Y(0)); pctx.lineTo(W - r, Y(0)); pctx.stroke();
    pctx.strokeRect(l, tp, W - l - r, H - tp - bt);
    pctx.fillStyle = '#333';
    pctx.fillText('tip deflection [m], beam y and z', W / 2 - 70, H - 6);
    pctx.fillText('+' + ymax.toPrecision(2) + ' m', 2, tp + 8);
    pctx.fillText('\u2212' + ymax.toPrecision(2) + ' m', 2, H - bt);
    pctx.fillText(t0.toFixed(1) + ' s', l, H - 6);
    pctx.fillText(t1.toFixed(1) + ' s', W - r - 34, H - 6);
    var legendX = l + 4, ci = 0;
    tips.forEach(function (t) {
      [0, 1].forEach(function (c) {
        var col = COLORS[ci++ % COLORS.length];
        pctx.strokeStyle = col; pctx.lineWidth = 1.2;
        pctx.beginPath();
        var step = Math.max(1, Math.floor(nFrames / (W - l - r) / 2));
        for (var i = 0; i < nFrames; i += step) {
          var x = X(times[i]), y = Y(t.yz[2 * i + c]);
          if (i === 0) pctx.moveTo(x, y); else pctx.lineTo(x, y);
        }
        pctx.stroke();
        pctx.fillStyle = col;
        var label = t.link + (c ? ' z' : ' y');
        pctx.fillText(label, legendX, 12);
        legendX += pctx.measureText(label).width + 10;
      });
    });
    var cx = X(times[state.frame]);
    pctx.strokeStyle = '#000'; pctx.lineWidth = 1;
    pctx.beginPath(); pctx.moveTo(cx, tp); pctx.lineTo(cx, H - bt); pctx.stroke();
  }

  // ---- UI -------------------------------------------------------------------------------
  var slider = $('slider');
  slider.max = String(Math.max(0, nFrames - 1));
  text($('title'), 'flexkane replay \u2014 ' + S.robot);
  document.title = 'flexkane replay: ' + S.robot;
  var flexNames = S.flex.map(function (f) { return f.name; });
  text($('info'), 'run ' + S.run + ' \u00b7 ' + S.integrator + ' \u00b7 stop: ' + S.stop + '\n' +
    'links: ' + S.links.join(', ') + '\n' +
    (flexNames.length ? 'flexible (drawn bent): ' + flexNames.join(', ') : 'no flexible link') +
    (S.ghost ? '\nghost: the rigid counterpart' : '') +
    (S.reference ? '\nblue trail: reference, ' + S.reference.link + ' tool point' : '') +
    (S.obstacles.length ? '\nobstacles: ' + S.obstacles.map(function (o) { return o.name; }).join(', ') : ''));
  text($('stride'), S.stride > 1 ? 'decimated for display: stride ' + S.stride + ' (one in ' + S.stride +
    ' of ' + S.rows + ' samples shown)'
    : 'all ' + S.rows + ' samples shown');
  var wl = $('warnings');
  S.warnings.forEach(function (w) { var li = document.createElement('li'); li.textContent = w; wl.appendChild(li); });
  if (!S.ghost) $('ghostbox').hidden = true;
  if (!S.reference) $('trailbox').hidden = true;
  if (!gl) {
    var li = document.createElement('li');
    li.textContent = 'WebGL is not available in this browser: the 3D view cannot be drawn';
    wl.appendChild(li);
  }

  function frameAt(t) { // the frame whose time is nearest t
    var a = 0, b = nFrames - 1;
    if (t <= times[0]) return 0;
    if (t >= times[b]) return b;
    while (b - a > 1) { var m = (a + b) >> 1; if (times[m] <= t) a = m; else b = m; }
    return (t - times[a] <= times[b] - t) ? a : b;
  }
  function show(frame) {
    state.frame = Math.max(0, Math.min(nFrames - 1, frame));
    slider.value = String(state.frame);
    var c = contactsAt[state.frame] || [];
    text($('time'), 't = ' + times[state.frame].toFixed(3) + ' s / ' + times[nFrames - 1].toFixed(3) + ' s');
    text($('contacts'), c.length ? 'contact: ' + c.map(function (x) {
      return x.a + ' \u2013 ' + x.b + ' (depth ' + (1000 * x.depth).toFixed(2) + ' mm)';
    }).join(', ') : '');
    render();
    drawPlot();
  }
  function setPlaying(p) {
    state.playing = p;
    text($('play'), p ? '\u23f8' : '\u25b6');
    if (p) {
      if (state.frame >= nFrames - 1) state.frame = 0;
      state.t = times[state.frame];
      last = null;
      requestAnimationFrame(tick);
    }
  }
  var last = null;
  function tick(now) {
    if (!state.playing) return;
    if (last !== null) state.t += (now - last) / 1000 * state.speed;
    last = now;
    var f = frameAt(state.t);
    if (state.t >= times[nFrames - 1]) { show(nFrames - 1); setPlaying(false); return; }
    if (f !== state.frame) show(f);
    requestAnimationFrame(tick);
  }
  $('play').addEventListener('click', function () { setPlaying(!state.playing); });
  slider.addEventListener('input', function () { show(parseInt(slider.value, 10)); state.t = times[state.frame]; });
  $('speed').addEventListener('change', function (e) { state.speed = parseFloat(e.target.value); });
  $('mag').addEventListener('change', function (e) { state.mag = parseFloat(e.target.value); render(); });
  $('ghost').addEventListener('change', render);
  $('trail').addEventListener('change', render);
  window.addEventListener('resize', render);
  window.addEventListener('keydown', function (e) {
    if (e.target && (e.target.tagName === 'SELECT' || e.target.tagName === 'INPUT')) return;
    if (e.key === ' ') { setPlaying(!state.playing); e.preventDefault(); }
    if (e.key === 'ArrowRight') { setPlaying(false); show(state.frame + 1); }
    if (e.key === 'ArrowLeft') { setPlaying(false); show(state.frame - 1); }
  });

  // Camera: orbit (drag), pan (shift or right drag), zoom (wheel), reset (double click).
  var drag = null;
  canvas.addEventListener('contextmenu', function (e) { e.preventDefault(); });
  canvas.addEventListener('pointerdown', function (e) {
    drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2 };
    canvas.setPointerCapture(e.pointerId);
  });
  canvas.addEventListener('pointermove', function (e) {
    if (!drag) return;
    var dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX; drag.y = e.clientY;
    if (drag.pan) {
      var s = cam.dist * 0.0015, cy = Math.cos(cam.yaw), sy = Math.sin(cam.yaw);
      var right = [-sy, cy, 0];
      var up = [-Math.sin(cam.pitch) * cy, -Math.sin(cam.pitch) * sy, Math.cos(cam.pitch)];
      for (var c = 0; c < 3; c++) cam.target[c] += s * (-dx * right[c] + dy * up[c]);
    } else {
      cam.yaw -= dx * 0.008;
      cam.pitch = Math.max(-1.55, Math.min(1.55, cam.pitch + dy * 0.008));
    }
    render();
  });
  canvas.addEventListener('pointerup', function () { drag = null; });
  canvas.addEventListener('wheel', function (e) {
    cam.dist *= Math.exp(e.deltaY * 0.001);
    e.preventDefault();
    render();
  }, { passive: false });
  canvas.addEventListener('dblclick', function () { resetCamera(); render(); });

  // #t=SECONDS opens the replay at that time, paused; without it the replay plays.
  // Optional: &mag=1|5|20 (deflection magnification), &view=YAW,PITCH,DIST (camera [rad, rad,
  // m] about the scene centre). Only numbers are read from the fragment.
  function hashParam(name) {
    var m = new RegExp('(?:^#|[#&])' + name + '=([-+0-9.eE,]+)').exec(location.hash);
    return m ? m[1].split(',').map(parseFloat) : null;
  }
  function hashTime() {
    var mag = hashParam('mag');
    if (mag && [1, 5, 20].indexOf(mag[0]) >= 0) { state.mag = mag[0]; $('mag').value = String(mag[0]); }
    var view = hashParam('view');
    if (view && view.length === 3 && view.every(isFinite) && view[2] > 0) {
      cam.yaw = view[0]; cam.pitch = Math.max(-1.55, Math.min(1.55, view[1])); cam.dist = view[2];
    }
    var t = hashParam('t');
    return t && isFinite(t[0]) ? t[0] : null;
  }
  function selfTest() {
    var out = {
      t: times[state.frame], frame: state.frame, mag: state.mag, frames: nFrames, stride: S.stride,
      webgl: !!gl, links: S.links, drawn_parts: parts.map(function (p) { return p.link; }),
      triangles: drawnTriangles, tips: {}, init_ms: Math.round(performance.now() - started),
      resources: performance.getEntriesByType('resource').length, csp_violations: violations,
      errors: errors
    };
    S.flex.forEach(function (f) { out.tips[f.name] = drawnTip(f, state.frame, 1); });
    text($('selftest'), JSON.stringify(out));
  }
  window.addEventListener('hashchange', function () {
    var t = hashTime();
    if (t !== null) { setPlaying(false); show(frameAt(t)); selfTest(); }
  });
  var t = hashTime();
  if (t !== null) {
    show(frameAt(t));
    selfTest();
  } else {
    show(0);
    setPlaying(true);
  }
})();
