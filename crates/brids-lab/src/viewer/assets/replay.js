"use strict";
// The brids replay player: decodes the data block (see replay_html.rs for the column
// format) and moves the beetle, the robots and their plumes over the inline SVG arena.
(function () {
  var statusEl = document.getElementById("status");
  var errorsEl = document.getElementById("errors");
  window.addEventListener("error", function (e) {
    errorsEl.textContent += "Script error: " + e.message + ". ";
    statusEl.setAttribute("data-error", e.message);
  });
  var D = JSON.parse(document.getElementById("data").textContent);
  var SVGNS = "http://www.w3.org/2000/svg";
  var PHASES = ["start", "travel", "spray", "end"];
  var PHASE_TEXT = {
    start: "episode start",
    travel: "robots travelling to their points",
    spray: "pumps on: spraying",
    end: "iteration over"
  };
  var BEHAVIOURS = ["hidden", "idle", "explore", "follow", "flee", "freeze"];

  function decode(text) {
    var out = [];
    if (text === "") return out;
    var v = 0;
    var toks = text.split(",");
    for (var i = 0; i < toks.length; i++) {
      var tok = toks[i];
      var star = tok.indexOf("*");
      var d = Number(star < 0 ? tok : tok.slice(0, star));
      var n = star < 0 ? 1 : Number(tok.slice(star + 1));
      if (!isFinite(d) || !isFinite(n)) throw new Error("bad token " + tok);
      for (var j = 0; j < n; j++) {
        v += d;
        out.push(v);
      }
    }
    return out;
  }

  var C = {};
  Object.keys(D.cols).forEach(function (k) {
    C[k] = decode(D.cols[k]);
    if (C[k].length !== D.frames) {
      throw new Error("column " + k + " has " + C[k].length + " values, not " + D.frames);
    }
  });
  var N = D.frames;
  var M = D.map;
  var T = C.t.map(function (v) { return v / 1000; });
  function px(mm) { return M.x0 + (mm / 10) * M.scale; }
  function py(mm) { return M.y0 + (M.h - mm / 10) * M.scale; }
  function deg360(d) { return ((d % 360) + 360) % 360; }
  function num(v, d) { return v === null || v === undefined ? "–" : Number(v).toFixed(d); }
  function el(id) { return document.getElementById(id); }

  var robots = [], plumes = [], beetles = [];
  for (var k = 0; k < D.robots; k++) {
    robots.push(el("robot" + k));
    plumes.push(el("plume" + k));
  }
  for (var b = 0; b < D.beetles; b++) beetles.push(el("beetle" + b));

  // The beetle's path as one string; frame i's trail is its first off[i] characters.
  var trailText = "", off = [];
  for (var i = 0; i < N; i++) {
    trailText += px(C.b0_x[i]).toFixed(1) + "," + py(C.b0_y[i]).toFixed(1) + " ";
    off.push(trailText.length);
  }
  var trail = document.createElementNS(SVGNS, "polyline");
  trail.setAttribute("fill", "none");
  trail.setAttribute("stroke", "#21918c");
  trail.setAttribute("stroke-width", "2");
  trail.setAttribute("stroke-linejoin", "round");
  el("trail").appendChild(trail);
  var pointsG = el("points");

  function place(node, x, y, h) {
    node.setAttribute("transform", "translate(" + px(x).toFixed(1) + " " + py(y).toFixed(1) +
      ") rotate(" + (-h) + ")");
  }

  // The iteration a frame shows: an iteration's end frame still shows it.
  function iterationOf(i) {
    var it = C.it[i];
    if (PHASES[C.ph[i]] === "end") it -= 1;
    return Math.max(0, Math.min(it, D.iters.length - 1));
  }

  function stateName(s) {
    if (s === null || s === undefined) return "–";
    if (D.encoding === "paper") {
      return s + " (heading " + 45 * Math.floor(s / 8) + "°, sub-goal " + 45 * (s % 8) + "°)";
    }
    if (D.encoding === "relative") {
      var rel = 45 * s;
      return s + " (sub-goal " + (rel === 0 ? "ahead" : rel <= 180 ? rel + "° left" : (360 - rel) + "° right") + ")";
    }
    return String(s);
  }

  function actionName(a) {
    if (a === null || a === undefined) return "–";
    if (!D.actions) return String(a);
    var nd = D.actions.dists.length;
    var ang = Math.round((360 * Math.floor(a / nd)) / D.actions.dirs);
    var side = ang === 0 ? "ahead" : ang === 180 ? "behind" : ang < 180 ? ang + "° left" : 360 - ang + "° right";
    return a + " (" + side + ", " + D.actions.dists[a % nd] + " cm)";
  }

  var shownIteration = -1;
  function drawPoints(it) {
    if (it === shownIteration) return;
    shownIteration = it;
    while (pointsG.firstChild) pointsG.removeChild(pointsG.firstChild);
    var rec = D.iters[it];
    if (!rec) return;
    rec.r.forEach(function (r, k) {
      var line = document.createElementNS(SVGNS, "line");
      line.setAttribute("x1", px(rec.bx * 10).toFixed(1));
      line.setAttribute("y1", py(rec.by * 10).toFixed(1));
      line.setAttribute("x2", px(r.x * 10).toFixed(1));
      line.setAttribute("y2", py(r.y * 10).toFixed(1));
      line.setAttribute("stroke", D.colours[k]);
      line.setAttribute("stroke-opacity", "0.35");
      line.setAttribute("stroke-dasharray", "3 3");
      pointsG.appendChild(line);
      var c = document.createElementNS(SVGNS, "circle");
      c.setAttribute("class", "point");
      c.setAttribute("cx", px(r.x * 10).toFixed(1));
      c.setAttribute("cy", py(r.y * 10).toFixed(1));
      c.setAttribute("r", "5");
      c.setAttribute("fill", r.c ? "white" : D.colours[k]);
      c.setAttribute("stroke", r.c ? D.colours[k] : "white");
      c.setAttribute("stroke-width", "1.5");
      pointsG.appendChild(c);
    });
    var g = document.createElementNS(SVGNS, "circle");
    g.setAttribute("cx", px(rec.gx * 10).toFixed(1));
    g.setAttribute("cy", py(rec.gy * 10).toFixed(1));
    g.setAttribute("r", "7");
    g.setAttribute("fill", "none");
    g.setAttribute("stroke", "#009E73");
    g.setAttribute("stroke-width", "2");
    pointsG.appendChild(g);
  }

  function row(name, value) { return "<tr><td>" + name + "</td><td>" + value + "</td></tr>"; }

  function info(i, it) {
    var rec = D.iters[it];
    var h = "<table>";
    h += row("time", T[i].toFixed(1) + " s of " + T[N - 1].toFixed(0) + " s");
    h += row("iteration", (it + 1) + " of " + D.iters.length);
    h += row("phase", PHASE_TEXT[PHASES[C.ph[i]]]);
    h += "<tr><th colspan=2>beetle</th></tr>";
    h += row("behaviour", BEHAVIOURS[C.b0_s[i]] + " (hidden state)");
    h += row("fear, adaptation", num(C.b0_f[i] / 100, 2) + ", " + num(C.b0_a[i] / 100, 2));
    if (rec) {
      h += row("field", (D.fields[rec.f] || rec.f) + ", sub-goal (" + rec.gx + ", " + rec.gy + ")");
      h += row("state s", stateName(rec.st));
      h += row("progress d", rec.d === null ? "–" : num(rec.d, 2) + " cm");
      rec.r.forEach(function (r, k) {
        h += "<tr><th colspan=2><span class=swatch style=\"background:" + D.colours[k] + "\"></span>robot " + k + "</th></tr>";
        h += row("action", actionName(r.a) + (r.c ? ", replaced (infeasible)" : ""));
        h += row("point", "(" + r.x + ", " + r.y + ") cm" + (r.ar ? "" : ", not reached"));
        h += row("reward ρ", r.rw === null ? "–" : num(r.rw, 3) + (r.e === null ? "" : " (e = " + num(r.e, 2) + " cm)"));
      });
      h += "<tr><th colspan=2>learner</th></tr>";
      h += row("α, ε", num(rec.al, 3) + ", " + num(rec.ep, 3));
      h += row("travel, spray", num(rec.tr, 1) + " s, " + num(rec.sp, 1) + " s");
      if (rec.end) h += row("end", "<span class=end>" + (rec.end === "success" ? "success" : "failure: " + rec.end.replace(/_/g, " ")) + "</span>");
    }
    if (D.derived) h += row("note", "from a trace alone: no actions, rewards, α or ε");
    el("info").innerHTML = h + "</table>";
  }

  var idx = 0;
  function show(i) {
    idx = Math.max(0, Math.min(N - 1, i | 0));
    for (var k = 0; k < D.robots; k++) {
      var x = C["r" + k + "_x"][idx], y = C["r" + k + "_y"][idx], h = C["r" + k + "_h"][idx];
      place(robots[k], x, y, h);
      place(plumes[k], x, y, h);
      plumes[k].setAttribute("visibility", C["r" + k + "_p"][idx] ? "visible" : "hidden");
    }
    for (var b = 0; b < D.beetles; b++) {
      place(beetles[b], C["b" + b + "_x"][idx], C["b" + b + "_y"][idx], C["b" + b + "_h"][idx]);
    }
    trail.setAttribute("points", trailText.slice(0, off[idx]));
    var it = iterationOf(idx);
    drawPoints(it);
    info(idx, it);
    el("scrub").value = String(idx);
    el("clock").textContent = "t = " + T[idx].toFixed(1) + " s · step " + (idx + 1) + "/" + N;
    var pose = C.b0_x[idx] + "," + C.b0_y[idx] + "," + deg360(C.b0_h[idx]);
    statusEl.setAttribute("data-frame", String(idx));
    statusEl.setAttribute("data-time", T[idx].toFixed(3));
    statusEl.setAttribute("data-iteration", String(it));
    statusEl.setAttribute("data-beetle", pose);
    statusEl.setAttribute("data-points", String(pointsG.querySelectorAll("circle.point").length));
    statusEl.textContent = "frame " + idx + " of " + N + " · t " + T[idx].toFixed(3) + " s · beetle (mm, mm, °) " + pose;
  }

  // The last frame at or before time t (s).
  function frameAt(t) {
    var lo = 0, hi = N - 1;
    if (t <= T[0]) return 0;
    while (lo < hi) {
      var mid = (lo + hi + 1) >> 1;
      if (T[mid] <= t) lo = mid; else hi = mid - 1;
    }
    return lo;
  }

  // Playback runs on animation frames, with a timer as a fallback: a page the browser
  // does not paint (headless, or a frame budget run in virtual time) still plays, at
  // about 10 steps a second of wall time. Time is read from one clock
  // (performance.now), and never runs backwards.
  var playing = false, last = 0, simT = 0, frameReq = 0, timer = 0;
  var playBtn = el("play"), speedSel = el("speed");
  function schedule() {
    frameReq = requestAnimationFrame(tick);
    timer = setTimeout(tick, 100);
  }
  function tick() {
    cancelAnimationFrame(frameReq);
    clearTimeout(timer);
    if (!playing) return;
    var now = performance.now();
    simT += (Math.max(0, now - last) / 1000) * Number(speedSel.value);
    last = now;
    var j = frameAt(simT);
    if (j !== idx) show(j);
    if (idx >= N - 1) { pause(); return; }
    schedule();
  }
  function play() {
    if (idx >= N - 1) show(0);
    playing = true;
    simT = T[idx];
    last = performance.now();
    playBtn.textContent = "❚❚ pause";
    statusEl.setAttribute("data-playing", "1");
    schedule();
  }
  function pause() {
    playing = false;
    cancelAnimationFrame(frameReq);
    clearTimeout(timer);
    playBtn.textContent = "▶ play";
    statusEl.setAttribute("data-playing", "0");
  }
  function toggle() { if (playing) pause(); else play(); }
  function seek(i) { show(i); simT = T[idx]; }
  function iterationStep(dir) {
    var starts = D.starts, cur = 0;
    for (var s = 0; s < starts.length; s++) if (starts[s] <= idx) cur = s;
    if (dir > 0) seek(cur + 1 < starts.length ? starts[cur + 1] : N - 1);
    else seek(idx > starts[cur] ? starts[cur] : starts[Math.max(0, cur - 1)]);
  }
  function speedStep(dir) {
    var n = speedSel.options.length;
    speedSel.selectedIndex = Math.max(0, Math.min(n - 1, speedSel.selectedIndex + dir));
  }

  function button(id, f) {
    el(id).addEventListener("click", function (e) { f(); e.currentTarget.blur(); });
  }
  button("play", toggle);
  button("prev", function () { seek(idx - 1); });
  button("next", function () { seek(idx + 1); });
  button("prev-it", function () { iterationStep(-1); });
  button("next-it", function () { iterationStep(1); });
  el("scrub").addEventListener("input", function (e) { seek(Number(e.target.value)); });
  document.addEventListener("keydown", function (e) {
    if (e.target && e.target.tagName === "SELECT") return;
    var keys = {
      " ": toggle,
      ArrowRight: function () { seek(idx + 1); },
      ArrowLeft: function () { seek(idx - 1); },
      "]": function () { iterationStep(1); },
      "[": function () { iterationStep(-1); },
      PageDown: function () { iterationStep(1); },
      PageUp: function () { iterationStep(-1); },
      "+": function () { speedStep(1); },
      "=": function () { speedStep(1); },
      "-": function () { speedStep(-1); },
      Home: function () { seek(0); },
      End: function () { seek(N - 1); }
    };
    var f = keys[e.key];
    if (f) { e.preventDefault(); f(); }
  });

  function fromHash() {
    var m = /[#&]t=([0-9.]+)/.exec(location.hash);
    var f = /[#&]frame=([0-9]+)/.exec(location.hash);
    if (m) seek(frameAt(Number(m[1])));
    else if (f) seek(Number(f[1]));
    if (/[#&]play\b/.test(location.hash) && !playing) play();
  }
  window.addEventListener("hashchange", fromHash);
  show(0);
  fromHash();
  statusEl.setAttribute("data-frames", String(N));
  statusEl.setAttribute("data-ready", "1");
})();
