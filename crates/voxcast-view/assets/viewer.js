// voxcast view: the page. The server renders; this script keeps the view state (one scene
// in the scene schema, minus the volume), turns input into render requests (at most one per
// animation frame, flagged interactive while input moves), and draws what comes back.
// `mountViewer(root, host)` runs one viewer in the markup under `root` (every element is
// looked up there, so two viewers on a page keep apart); `host` carries the messages: the
// page's WebSocket (`socketHost`, viewer-socket.js) or a Jupyter widget's comm.
"use strict";
// host: { open({ text, binary, closed }), send(msg), close(), initialView(helloScene),
//   viewSettled(state) } — `initialView` and `viewSettled` may be absent.
function mountViewer(root, host) {
  const $ = (id) => root.querySelector("#" + id);
  const api = { frames: [], errors: [], lastFinal: null, hello: null, probe: null, slices: {}, record: false, recorded: [] };
  root.voxcast = api;
  let stopped = false;

  let hello = null;
  let state = null; // { transfer_function, camera, image, render }
  let start = null; // the starting state, for reset
  let baseTf = null; // the transfer function at shift 0 (explicit points)
  let shift = 0;
  let nextId = 1;
  let dirty = false;
  let interactive = false;
  let lastInput = 0;
  let dirtySince = 0; // the first input not yet sent
  let awaiting = null; // { id, at }: the interactive request whose first frame is still due
  const inputAt = new Map();
  let sentAt = new Map();
  const viewsSent = new Map();
  let shotId = null;
  const hidden = new Map();
  let crosshair = [0, 0, 0];
  let sliceWindow = [0, 1];
  const fpsTimes = [];

  // ---------- connection ----------
  function connect() {
    host.open({ text: onText, binary: onBinary, closed: status });
  }
  function send(msg) {
    if (!stopped) host.send(msg);
  }
  function onText(m) {
    if (m.type === "hello") return onHello(m);
    if (m.type === "error") {
      api.errors.push(m);
      return status("error: " + m.message);
    }
    if (m.type === "probe") return onProbe(m);
    if (m.type === "scene") return download(new Blob([m.json], { type: "application/json" }), "scene.json");
  }
  function onBinary(buf) {
    const dv = new DataView(buf);
    const n = dv.getUint32(0, true);
    const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 4, n)));
    const bytes = new Uint8Array(buf, 4 + n);
    if (header.type === "frame") onFrame(header, bytes);
    else if (header.type === "slice") onSlice(header, bytes);
    else if (header.type === "histogram2d") onJointHistogram(header, bytes);
  }

  // ---------- state ----------
  function clone(v) {
    return JSON.parse(JSON.stringify(v));
  }
  // The transfer function with explicit points (a preset's filled in), as the editor needs.
  function explicitTf(tf) {
    const out = clone(tf);
    if (out.preset) {
      const p = hello.presets.find((q) => q.name === out.preset);
      if (p) {
        out.space = out.space || p.tf.space;
        out.opacity = out.opacity || p.tf.opacity;
        out.color = out.color || p.tf.color;
        out.unit_distance = out.unit_distance || p.tf.unit_distance;
        if (!out.gradient_opacity && p.tf.gradient_opacity) out.gradient_opacity = p.tf.gradient_opacity;
      }
      delete out.preset;
    }
    out.space = out.space || "normalized";
    return out;
  }
  function onHello(m) {
    hello = m;
    api.hello = m;
    state = clone(host.initialView ? host.initialView(m.scene) : m.scene);
    start = clone(m.scene);
    baseTf = explicitTf(state.transfer_function);
    buildChannels();
    const d = m.volume.dims;
    crosshair = d.map((n) => Math.floor(n / 2));
    sliceWindow = [m.volume.range[0], m.volume.range[1]];
    $("view").width = state.image.width;
    $("view").height = state.image.height;
    buildControls();
    buildLabels();
    buildClip();
    setupTf2d();
    applyTf(false);
    requestSlices();
    requestRender(false);
  }
  function dataRange() {
    return channelRange();
  }
  // TF positions ↔ editor x in [0, 1] over the data range.
  function toX(p) {
    if (baseTf.space === "data") {
      const [lo, hi] = dataRange();
      return (p - lo) / (hi - lo || 1);
    }
    return p;
  }
  function fromX(x) {
    if (baseTf.space === "data") {
      const [lo, hi] = dataRange();
      return lo + x * (hi - lo);
    }
    return x;
  }
  function tfSpan() {
    if (baseTf.space === "data") {
      const [lo, hi] = dataRange();
      return hi - lo;
    }
    return 1;
  }
  // The shifted function goes to the renderer; the editor edits the unshifted one.
  function applyTf(render = true, moving = false) {
    const s = shift * tfSpan();
    const tf = clone(baseTf);
    tf.opacity = tf.opacity.map(([p, a]) => [p + s, a]);
    tf.color = tf.color.map(([p, c]) => [p + s, c]);
    setEditedTf(tf);
    refreshChannelSwatch();
    drawTf();
    if (render) requestRender(moving);
  }
  function requestRender(moving) {
    if (!dirty) dirtySince = performance.now();
    dirty = true;
    interactive = moving;
    if (moving) lastInput = performance.now();
    // Sent from the input event itself when the connection is free: waiting for the next
    // animation frame would add up to 16 ms to every frame's latency.
    trySend();
  }
  function viewState(image) {
    const v = clone(state);
    if (image) v.image = image;
    return v;
  }
  // While input moves, one request at a time: the next goes as soon as the last one's first
  // frame is in (or after 250 ms), so each is rendered rather than cancelled by the next;
  // the server still cancels whatever is in flight when a newer request arrives.
  function trySend() {
    const now = performance.now();
    const free = !interactive || !awaiting || now - awaiting.at > 250;
    if (dirty && hello && free) {
      dirty = false;
      const id = nextId++;
      sentAt.set(id, now);
      inputAt.set(id, dirtySince);
      // Cancelled requests never get a frame: forget the oldest.
      for (const m of [sentAt, inputAt]) if (m.size > 500) m.delete(m.keys().next().value);
      awaiting = interactive ? { id, at: now } : null;
      const view = viewState();
      viewsSent.set(id, view);
      if (viewsSent.size > 500) viewsSent.delete(viewsSent.keys().next().value);
      send({ type: "render", id, interactive, quality: +$("quality").value, view });
      if (!interactive && host.viewSettled) host.viewSettled(clone(state));
    }
  }
  function pump() {
    // Input that stopped without an explicit end (a wheel) gets its final request.
    if (interactive && performance.now() - lastInput > 150 && !dragging) {
      interactive = false;
      dirty = true;
    }
    trySend();
    if (!stopped) requestAnimationFrame(pump);
  }

  // ---------- frames ----------
  async function onFrame(h, bytes) {
    const t = performance.now();
    const sent = sentAt.get(h.id);
    const latency = sent === undefined ? null : t - sent;
    // From the first input that this request carried to its first frame.
    if (h.level === 0 && inputAt.has(h.id)) h.input_to_frame_ms = t - inputAt.get(h.id);
    inputAt.delete(h.id);
    if (awaiting && h.id >= awaiting.id) {
      awaiting = null;
      // The input gathered while this frame was made goes out now, not at the next tick.
      trySend();
    }
    const blob = new Blob([bytes], { type: h.format === "png" ? "image/png" : "image/jpeg" });
    h.bytes = bytes.length;
    h.received_ms = t;
    api.frames.push(h);
    if (api.record) api.recorded.push({ header: h, bytes: bytes.slice(), view: viewsSent.get(h.id) });
    if (api.frames.length > 2000) api.frames.splice(0, 1000);
    if (hidden.has(h.id)) {
      if (h.final) {
        api.lastHidden = h;
        hidden.get(h.id)(bytes.slice());
        hidden.delete(h.id);
      }
      return;
    }
    if (h.id === shotId) {
      if (h.final) {
        shotId = null;
        download(blob, "voxcast.png");
      }
      return;
    }
    if (h.id < latestDrawn) return;
    latestDrawn = h.id;
    const img = await createImageBitmap(blob);
    const c = $("view");
    const g = c.getContext("2d");
    g.save();
    g.fillStyle = cssColor(state.image.background);
    g.fillRect(0, 0, c.width, c.height);
    // Coarse frames are drawn stretched with smoothing: upscaled, never blocky.
    g.imageSmoothingEnabled = true;
    g.imageSmoothingQuality = "high";
    g.drawImage(img, 0, 0, c.width, c.height);
    g.restore();
    onClipFrame(h);
    if (!h.final) api.lastCoarse = { id: h.id, header: h, jpeg: bytes.slice(), view: viewsSent.get(h.id) };
    if (h.final) {
      api.lastFinal = { id: h.id, header: h, png: bytes.slice(), view: viewsSent.get(h.id) };
      sentAt.delete(h.id);
    }
    fpsTimes.push(t);
    while (fpsTimes.length && t - fpsTimes[0] > 1000) fpsTimes.shift();
    const sps = h.samples / Math.max(h.render_ms, 1e-3) / 1e3;
    const mem = (h.memory_bytes + hello.volume.bytes) / 1048576;
    status(
      `${h.final ? "full quality" : "refining"} · pass ${h.level + 1}/${h.levels} · step ×${h.step_factor}` +
        (h.scale > 1 ? ` · 1/${h.scale} res` : "") +
        `\nframe ${h.render_ms.toFixed(1)} ms · ${fpsTimes.length} fps · ${sps.toFixed(1)} M samples/s` +
        (latency !== null ? ` · input→frame ${latency.toFixed(0)} ms` : "") +
        ` · ${h.format} ${(h.bytes / 1024).toFixed(0)} KiB · memory ${mem.toFixed(1)} MiB · ${h.backend}`
    );
  }
  let latestDrawn = 0;
  function status(s) {
    $("status").textContent = s;
  }
  function cssColor(rgb) {
    return `rgb(${rgb.map((v) => Math.round(Math.min(Math.max(v, 0), 1) * 255)).join(",")})`;
  }
  function hexColor(rgb) {
    return "#" + rgb.map((v) => Math.round(Math.min(Math.max(v, 0), 1) * 255).toString(16).padStart(2, "0")).join("");
  }
  function fromHex(hex) {
    return [1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16) / 255);
  }
  function download(blob, name) {
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob);
    a.download = name;
    document.body.appendChild(a);
    a.click();
    setTimeout(() => {
      URL.revokeObjectURL(a.href);
      a.remove();
    }, 1000);
  }

  // ---------- camera ----------
  const V = {
    add: (a, b) => a.map((x, i) => x + b[i]),
    sub: (a, b) => a.map((x, i) => x - b[i]),
    mul: (a, s) => a.map((x) => x * s),
    dot: (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2],
    cross: (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]],
    norm: (a) => {
      const l = Math.hypot(...a);
      return l > 0 ? a.map((x) => x / l) : a;
    },
  };
  // The engine's orbit (camera.rs): azimuth about up, then elevation towards up.
  function rotate(v, axis, deg) {
    const r = (deg * Math.PI) / 180, s = Math.sin(r), c = Math.cos(r);
    const k = V.norm(axis);
    return V.add(V.add(V.mul(v, c), V.mul(V.cross(k, v), s)), V.mul(k, V.dot(k, v) * (1 - c)));
  }
  function eyeDirection(cam) {
    const d = rotate(V.norm(cam.direction), cam.up, cam.azimuth);
    const right = V.cross(cam.up, d);
    if (Math.hypot(...right) < 1e-12) return d;
    return rotate(d, right, -cam.elevation);
  }
  function centre() {
    const [lo, hi] = hello.volume.bounds;
    return V.mul(V.add(lo, hi), 0.5);
  }
  function diagonal() {
    const [lo, hi] = hello.volume.bounds;
    return Math.hypot(...V.sub(hi, lo));
  }
  // A person's input changes the orbit form; an explicit eye (from a scene file) is first
  // turned into it so the turntable can take over.
  function orbitForm() {
    const cam = state.camera;
    if (cam.eye) {
      const target = cam.target || centre();
      const d = V.sub(cam.eye, target);
      cam.direction = V.norm(d);
      cam.distance_factor = Math.hypot(...d) / diagonal();
      cam.azimuth = 0;
      cam.elevation = 0;
      delete cam.eye;
    }
    if (cam.view) {
      const v = hello.views[cam.view];
      cam.direction = v.direction;
      cam.up = v.up;
      delete cam.view;
    }
  }
  function orbit(dx, dy) {
    orbitForm();
    const cam = state.camera;
    cam.azimuth = wrap(cam.azimuth - dx * 0.4);
    cam.elevation = Math.max(-89, Math.min(89, cam.elevation + dy * 0.4));
    requestRender(true);
  }
  function wrap(a) {
    return ((((a + 180) % 360) + 360) % 360) - 180;
  }
  function pan(dx, dy) {
    orbitForm();
    const cam = state.camera;
    const d = eyeDirection(cam);
    const forward = V.mul(d, -1);
    const right = V.norm(V.cross(forward, cam.up));
    const up = V.cross(right, forward);
    const dist = cam.distance_factor * diagonal();
    const perPixel = (2 * dist * Math.tan((cam.fov_y_deg * Math.PI) / 360)) / state.image.height;
    const target = cam.target || centre();
    cam.target = V.add(target, V.add(V.mul(right, -dx * perPixel), V.mul(up, dy * perPixel)));
    requestRender(true);
  }
  function zoom(factor) {
    orbitForm();
    const cam = state.camera;
    cam.distance_factor = Math.max(0.05, Math.min(20, cam.distance_factor * factor));
    requestRender(true);
  }
  function setView(name) {
    const cam = state.camera;
    delete cam.eye;
    delete cam.target;
    cam.view = name;
    cam.azimuth = 0;
    cam.elevation = 0;
    requestRender(false);
  }

  let dragging = false;
  function setupCamera() {
    const c = $("view");
    const pointers = new Map();
    let last = null;
    let pinch = null;
    c.addEventListener("contextmenu", (e) => e.preventDefault());
    c.addEventListener("pointerdown", (e) => {
      c.setPointerCapture(e.pointerId);
      pointers.set(e.pointerId, { x: e.clientX, y: e.clientY });
      last = { x: e.clientX, y: e.clientY, pan: e.button === 1 || e.button === 2 || e.shiftKey };
      dragging = true;
      if (pointers.size === 2) pinch = pinchState(pointers);
    });
    c.addEventListener("pointermove", (e) => {
      if (!pointers.has(e.pointerId)) return;
      pointers.set(e.pointerId, { x: e.clientX, y: e.clientY });
      if (pointers.size === 2 && pinch) {
        const now = pinchState(pointers);
        zoom(pinch.d / Math.max(now.d, 1));
        pan(now.x - pinch.x, now.y - pinch.y);
        pinch = now;
        return;
      }
      const dx = e.clientX - last.x, dy = e.clientY - last.y;
      last.x = e.clientX;
      last.y = e.clientY;
      if (dx === 0 && dy === 0) return;
      if (last.pan) pan(dx, dy);
      else orbit(dx, dy);
    });
    const end = (e) => {
      if (!pointers.delete(e.pointerId)) return;
      if (pointers.size < 2) pinch = null;
      if (pointers.size === 0) {
        dragging = false;
        requestRender(false);
      }
    };
    c.addEventListener("pointerup", end);
    c.addEventListener("pointercancel", end);
    c.addEventListener("wheel", (e) => {
      e.preventDefault();
      zoom(Math.exp(e.deltaY * 0.001));
    }, { passive: false });
    c.addEventListener("dblclick", () => {
      delete state.camera.target;
      requestRender(false);
    });
  }
  function pinchState(pointers) {
    const [a, b] = [...pointers.values()];
    return { d: Math.hypot(a.x - b.x, a.y - b.y), x: (a.x + b.x) / 2, y: (a.y + b.y) / 2 };
  }

  // ---------- controls ----------
  // Each control's getter, to show a state set from outside (the kernel of a widget).
  const refreshers = [];
  function bind(id, get, set, event = "input") {
    const el = $(id);
    get(el);
    refreshers.push(() => get(el));
    el.addEventListener(event, () => {
      set(el);
      requestRender(event === "input" && el.type === "range");
    });
    if (el.type === "range") el.addEventListener("change", () => requestRender(false));
  }
  function buildControls() {
    const r = state.render, sh = r.shading;
    bind("projection", (e) => (e.value = state.camera.projection), (e) => (state.camera.projection = e.value), "change");
    bind("mode", (e) => (e.value = r.mode), (e) => {
      r.mode = e.value;
      if (r.mode === "isosurface" && r.iso_value === undefined) r.iso_value = +$("iso").value;
      if (isProjection()) windowTf();
      showIso();
    }, "change");
    const [lo, hi] = dataRange();
    const isoSpace = () => baseTf.space;
    const iso = $("iso");
    if (isoSpace() === "data") {
      iso.min = lo;
      iso.max = hi;
      iso.step = (hi - lo) / 1000 || 0.001;
    }
    bind("iso", (e) => (e.value = r.iso_value !== undefined ? r.iso_value : (+e.min + +e.max) / 2), (e) => {
      r.iso_value = +e.value;
      $("iso-out").textContent = (+e.value).toPrecision(4);
    });
    showIso();
    bind("interpolation", (e) => (e.value = r.interpolation), (e) => (r.interpolation = e.value), "change");
    bind("classification", (e) => (e.value = r.classification), (e) => (r.classification = e.value), "change");
    bind("shading", (e) => (e.checked = sh.enabled), (e) => (sh.enabled = e.checked), "change");
    bind("light", (e) => (e.value = sh.light), (e) => {
      sh.light = e.value;
      if (sh.light === "directional" && !sh.light_direction) sh.light_direction = eyeDirection(state.camera);
    }, "change");
    for (const k of ["ambient", "diffuse", "specular"]) bind(k, (e) => (e.value = sh[k]), (e) => (sh[k] = +e.value));
    bind("step", (e) => {
      e.min = Math.max(hello.limits.min_step, 0.1);
      e.value = r.step;
      $("step-out").textContent = r.step;
    }, (e) => {
      r.step = +e.value;
      $("step-out").textContent = e.value;
    });
    $("quality").addEventListener("input", () => ($("quality-out").textContent = $("quality").value));
    bind("background", (e) => (e.value = hexColor(state.image.background)), (e) => {
      state.image.background = fromHex(e.value);
      state.image.composite_background = true;
    });
    for (const b of root.querySelectorAll("#views button[data-view]")) {
      b.addEventListener("click", () => setView(b.dataset.view));
    }
    $("reset").addEventListener("click", () => {
      state.camera = clone(start.camera);
      requestRender(false);
    });
    const preset = $("preset");
    fillList(preset, hello.presets.map((p) => ({ name: p.name, title: p.description, group: p.source })));
    preset.value = start.transfer_function.preset || "";
    preset.addEventListener("change", () => {
      if (!preset.value) return;
      baseTf = explicitTf({ preset: preset.value });
      presetLighting(hello.presets.find((p) => p.name === preset.value));
      shift = 0;
      $("shift").value = 0;
      $("shift-out").textContent = "0";
      $("gradient-opacity").checked = !!baseTf.gradient_opacity;
      applyTf();
    });
    const cm = $("colormap");
    fillList(cm, colormapList());
    cm.addEventListener("change", () => {
      if (!cm.value) return;
      const stops = colormapStops(cm.value);
      // The map spans the opacity curve's extent (or the whole range without one).
      const xs = baseTf.opacity.filter(([, a]) => a > 0).map(([p]) => toX(p));
      const x0 = xs.length ? Math.max(0, Math.min(...xs) - 0.02) : 0;
      const x1 = xs.length ? Math.min(1, Math.max(...xs) + 0.02) : 1;
      baseTf.color = stops.map(([t, c]) => [fromX(x0 + (x1 - x0) * t), c]);
      applyTf();
    });
    bind("shift", () => {}, (e) => {
      shift = +e.value;
      $("shift-out").textContent = (shift * tfSpan()).toPrecision(3);
      applyTf(false);
    });
    bind("gradient-opacity", (e) => (e.checked = !!baseTf.gradient_opacity), (e) => {
      if (e.checked) baseTf.gradient_opacity = [[0, 0], [0.02, 1]];
      else delete baseTf.gradient_opacity;
      applyTf(false);
    }, "change");
    const w = $("window"), l = $("level");
    for (const el of [w, l]) {
      el.min = el === w ? (hi - lo) / 1000 : lo;
      el.max = el === w ? hi - lo : hi;
      el.step = (hi - lo) / 1000 || 0.001;
    }
    w.value = hi - lo;
    l.value = (hi + lo) / 2;
    const onWl = (moving) => {
      const half = +w.value / 2;
      sliceWindow = [+l.value - half, +l.value + half];
      requestSlices();
      if (isProjection()) {
        windowTf();
        requestRender(moving);
      }
    };
    w.addEventListener("input", () => onWl(true));
    l.addEventListener("input", () => onWl(true));
    w.addEventListener("change", () => onWl(false));
    l.addEventListener("change", () => onWl(false));
    $("linear-slices").addEventListener("change", drawSlices);
    $("save").addEventListener("click", () => send({ type: "save", id: nextId++, view: viewState() }));
    $("screenshot").addEventListener("click", screenshot);
    setupCamera();
    setupTfEditor();
    setupSlices();
  }
  function showIso() {
    $("iso-row").style.display = state.render.mode === "isosurface" ? "" : "none";
  }
  function isProjection() {
    return ["mip", "minip", "average"].includes(state.render.mode);
  }
  // Window/level as the projections' transfer function: a grey ramp over the window.
  function windowTf() {
    const [a, b] = sliceWindow;
    const p = baseTf.space === "data" ? [a, b] : [toXData(a), toXData(b)];
    baseTf.opacity = [[p[0], 0], [p[1], 1]];
    baseTf.color = [[p[0], [0, 0, 0]], [p[1], [1, 1, 1]]];
    applyTf(false);
  }
  function toXData(v) {
    const [lo, hi] = dataRange();
    return (v - lo) / (hi - lo || 1);
  }
  function screenshot() {
    const k = +$("shot-size").value;
    if (k === 1 && api.lastFinal) {
      return download(new Blob([api.lastFinal.png], { type: "image/png" }), "voxcast.png");
    }
    const im = clone(state.image);
    im.width *= k;
    im.height *= k;
    shotId = nextId++;
    send({ type: "render", id: shotId, interactive: false, view: viewState(im) });
  }

  /*VIEWER_TF_JS*/
  /*VIEWER_SLICES_JS*/
  /*VIEWER_LABELS_JS*/
  /*VIEWER_CHANNELS_JS*/
  /*VIEWER_CLIP_JS*/
  /*VIEWER_TF2D_JS*/

  // For the browser tests and the benchmark: the state, and where things are on screen.
  api.state = () => clone(state);
  api.tfPoint = (i) => {
    const c = $("tf"), r = c.getBoundingClientRect();
    const [x, y] = tfXY(c, toX(baseTf.opacity[i][0] + shift * tfSpan()), baseTf.opacity[i][1]);
    return { x: r.left + (x * r.width) / c.width, y: r.top + (y * r.height) / c.height };
  };
  api.idle = () => !dragging && !interactive && !dirty;
  // Renders `view` at full quality without showing it; resolves with the PNG bytes.
  api.renderFull = (view) =>
    new Promise((resolve) => {
      const id = nextId++;
      hidden.set(id, resolve);
      send({ type: "render", id, interactive: false, view });
    });
  api.setTf = (tf) => {
    baseTf = explicitTf(tf);
    shift = 0;
    applyTf(true, false);
  };

  // A state set from outside (the kernel of a widget): the view, the controls and the editor
  // follow, and it renders. Objects the controls hold (render, shading) are updated in place.
  api.setView = (view) => {
    if (!hello) return;
    const sh = state.render.shading;
    assignInPlace(sh, view.render.shading || {});
    assignInPlace(state.render, Object.assign({}, view.render, { shading: sh }));
    state.camera = clone(view.camera);
    state.image = clone(view.image);
    $("view").width = state.image.width;
    $("view").height = state.image.height;
    if (view.channels && state.channels) state.channels = clone(view.channels);
    baseTf = explicitTf(channel === null ? view.transfer_function : state.channels[channel].transfer_function);
    shift = 0;
    $("shift").value = 0;
    $("shift-out").textContent = "0";
    $("preset").value = (channel === null ? view.transfer_function.preset : "") || "";
    for (const r of refreshers) r();
    showIso();
    applyTf(false);
    requestRender(false);
  };
  function assignInPlace(target, src) {
    for (const k of Object.keys(target)) if (!(k in src)) delete target[k];
    for (const [k, v] of Object.entries(src)) if (target[k] !== v) target[k] = clone(v);
  }
  // Ends this viewer: no more frames are asked for, the host's channel closes.
  api.destroy = () => {
    stopped = true;
    host.close();
  };

  connect();
  requestAnimationFrame(pump);
  return api;
}
