// voxcast view, part of the page's one script (assets.rs inlines it after viewer-clip.js,
// inside viewer.js's closure, whose state it shares): the 2D transfer-function editor — the
// value × gradient-magnitude histogram (asked of the server once) with the primitives of
// `transfer_function.two_d` (box, triangle, gaussian) drawn over it, moved by their centre
// handle and resized by their corner handle; colour and opacity of the selected one.
// Axes: values in the function's space (as the 1D editor), gradient magnitudes in that
// value unit per voxel length (the shortest spacing), as the scene key has them.
  // ---------- 2D transfer-function editor ----------
  let joint = null; // { header, img } once the server has sent it
  let jointAsked = false;
  let tf2dSelected = 0;
  let tf2dDrag = null; // { handle: "move"|"size", last: [x, g] }
  const TF2D_PAD = 6;
  function askJoint() {
    if (jointAsked) return;
    jointAsked = true;
    send({ type: "histogram2d", id: nextId++ });
  }
  async function onJointHistogram(h, bytes) {
    joint = { header: h, img: await createImageBitmap(new Blob([bytes], { type: "image/png" })) };
    api.jointHistogram = h;
    // Ticked before the axes were known: the first primitive is placed now.
    if (tf2dPending) enableTf2d();
    drawTf2d();
  }
  let tf2dPending = false;
  function enableTf2d() {
    tf2dPending = false;
    baseTf.two_d = { primitives: [newPrimitive("triangle")] };
    tf2dSelected = 0;
    syncTf2dControls();
    drawTf2d();
    applyTf();
  }
  // The value unit of the function's space in data units, and the largest gradient of the
  // histogram in the editor's gradient unit.
  function tf2dUnit() {
    const [lo, hi] = dataRange();
    return baseTf.space === "data" ? 1 : hi - lo || 1;
  }
  function jointTop() {
    if (!joint) return 1;
    return (joint.header.max_gradient * joint.header.min_spacing) / tf2dUnit() || 1;
  }
  function gradientTop() {
    const t = baseTf.two_d;
    return t && t.gradient_range ? t.gradient_range[1] : jointTop();
  }
  // Editor pixels ↔ (value position, gradient).
  function tf2dXY(c, v, g) {
    return [TF2D_PAD + toX(v) * (c.width - 2 * TF2D_PAD), c.height - TF2D_PAD - (g / gradientTop()) * (c.height - 2 * TF2D_PAD)];
  }
  function tf2dFromXY(c, px, py) {
    const x = Math.min(1, Math.max(0, (px - TF2D_PAD) / (c.width - 2 * TF2D_PAD)));
    const y = Math.min(1, Math.max(0, (c.height - TF2D_PAD - py) / (c.height - 2 * TF2D_PAD)));
    return [fromX(x), y * gradientTop()];
  }
  function primitives() {
    return (baseTf.two_d && baseTf.two_d.primitives) || [];
  }
  // Each primitive's handles (value, gradient): where it moves from and where it is sized.
  function tf2dHandles(p) {
    const G = gradientTop();
    if (p.kind === "box") {
      const g = p.gradient || [0, G];
      return { move: [(p.value[0] + p.value[1]) / 2, (g[0] + g[1]) / 2], size: [p.value[1], g[1]] };
    }
    if (p.kind === "triangle") return { move: [p.value, p.gradient[1] / 2], size: [p.value + p.width / 2, p.gradient[1]] };
    if (p.kind === "gaussian") return { move: p.center, size: [p.center[0] + p.sigma[0], p.center[1] + p.sigma[1]] };
    return null;
  }
  function drawTf2d() {
    const c = $("tf2d");
    const g = c.getContext("2d");
    g.fillStyle = "#10131a";
    g.fillRect(0, 0, c.width, c.height);
    if (joint) {
      // The histogram spans the data range and [0, its largest gradient].
      const [x0, y0] = tf2dXY(c, fromX(0), jointTop());
      const [x1, y1] = tf2dXY(c, fromX(1), 0);
      g.globalAlpha = 0.85;
      g.imageSmoothingEnabled = true;
      g.drawImage(joint.img, x0, y0, x1 - x0, y1 - y0);
      g.globalAlpha = 1;
    }
    primitives().forEach((p, i) => {
      const col = p.color ? cssColor(p.color) : "#fff";
      g.strokeStyle = col;
      g.lineWidth = i === tf2dSelected ? 2.5 : 1.2;
      g.beginPath();
      if (p.kind === "box") {
        const gr = p.gradient || [0, gradientTop()];
        const [ax, ay] = tf2dXY(c, p.value[0], gr[1]), [bx, by] = tf2dXY(c, p.value[1], gr[0]);
        g.rect(ax, ay, bx - ax, by - ay);
      } else if (p.kind === "triangle") {
        const [hx, hy] = tf2dXY(c, p.value, 0);
        const [lx, ty] = tf2dXY(c, p.value - p.width / 2, p.gradient[1]);
        const [rx] = tf2dXY(c, p.value + p.width / 2, p.gradient[1]);
        g.moveTo(hx, hy);
        g.lineTo(lx, ty);
        g.lineTo(rx, ty);
        g.closePath();
        if (p.gradient[0] > 0) {
          const [, ly] = tf2dXY(c, p.value, p.gradient[0]);
          g.moveTo(TF2D_PAD, ly);
          g.lineTo(c.width - TF2D_PAD, ly);
        }
      } else if (p.kind === "gaussian") {
        const [cx, cy] = tf2dXY(c, p.center[0], p.center[1]);
        const [sx, sy] = tf2dXY(c, p.center[0] + p.sigma[0], p.center[1] + p.sigma[1]);
        g.ellipse(cx, cy, Math.abs(sx - cx), Math.abs(cy - sy), 0, 0, 2 * Math.PI);
      }
      g.stroke();
      const hs = tf2dHandles(p);
      if (hs && i === tf2dSelected) {
        for (const [name, [v, gr]] of Object.entries(hs)) {
          const [x, y] = tf2dXY(c, v, gr);
          g.fillStyle = name === "move" ? "#ffd060" : "#7ab";
          g.fillRect(x - 4, y - 4, 8, 8);
        }
      }
    });
  }
  function syncTf2dControls() {
    const p = primitives()[tf2dSelected];
    const on = !!baseTf.two_d;
    $("tf2d-on").checked = on || tf2dPending;
    for (const id of ["tf2d-box", "tf2d-triangle", "tf2d-gaussian", "tf2d-delete", "tf2d-color", "tf2d-opacity"]) $(id).disabled = !on;
    if (p && p.color) $("tf2d-color").value = hexColor(p.color);
    if (p && p.opacity !== undefined) $("tf2d-opacity").value = p.opacity;
  }
  // A new primitive at the middle of the value range, a third of the way up the gradients.
  function newPrimitive(kind) {
    const mid = fromX(0.5), w = fromX(0.6) - fromX(0.4), G = gradientTop();
    if (kind === "box") return { kind, value: [fromX(0.4), fromX(0.6)], gradient: [0, G / 3], color: [1, 0.8, 0.6], opacity: 0.5 };
    if (kind === "triangle") return { kind, value: mid, width: w, gradient: [0, G / 2], color: [1, 1, 1], opacity: 0.8 };
    return { kind: "gaussian", center: [mid, G / 4], sigma: [w / 2, G / 8], color: [0.6, 0.8, 1], opacity: 0.6 };
  }
  function setupTf2d() {
    const c = $("tf2d");
    $("tf2d-panel").addEventListener("toggle", () => $("tf2d-panel").open && askJoint());
    if ($("tf2d-panel").open || baseTf.two_d) askJoint();
    $("tf2d-on").addEventListener("change", () => {
      if ($("tf2d-on").checked) {
        askJoint();
        if (joint) enableTf2d();
        else tf2dPending = true;
        return;
      }
      tf2dPending = false;
      delete baseTf.two_d;
      syncTf2dControls();
      drawTf2d();
      applyTf();
    });
    for (const kind of ["box", "triangle", "gaussian"]) {
      $("tf2d-" + kind).addEventListener("click", () => {
        if (!baseTf.two_d) return;
        baseTf.two_d.primitives.push(newPrimitive(kind));
        tf2dSelected = baseTf.two_d.primitives.length - 1;
        syncTf2dControls();
        drawTf2d();
        applyTf();
      });
    }
    $("tf2d-delete").addEventListener("click", () => {
      const ps = primitives();
      if (ps.length < 2) return; // the key needs one primitive; untick the box to drop it
      ps.splice(tf2dSelected, 1);
      tf2dSelected = Math.min(tf2dSelected, ps.length - 1);
      syncTf2dControls();
      drawTf2d();
      applyTf();
    });
    $("tf2d-color").addEventListener("input", () => {
      const p = primitives()[tf2dSelected];
      if (!p || !p.color) return;
      p.color = fromHex($("tf2d-color").value);
      drawTf2d();
      applyTf(true, false);
    });
    $("tf2d-opacity").addEventListener("input", () => {
      const p = primitives()[tf2dSelected];
      if (!p || p.opacity === undefined) return;
      p.opacity = +$("tf2d-opacity").value;
      applyTf(true, true);
    });
    $("tf2d-opacity").addEventListener("change", () => applyTf(true, false));
    const pos = (e) => {
      const r = c.getBoundingClientRect();
      return [((e.clientX - r.left) * c.width) / r.width, ((e.clientY - r.top) * c.height) / r.height];
    };
    c.addEventListener("pointerdown", (e) => {
      const [px, py] = pos(e);
      let best = null, bestD = 9;
      primitives().forEach((p, i) => {
        const hs = tf2dHandles(p);
        if (!hs) return;
        for (const [name, [v, g]] of Object.entries(hs)) {
          const [x, y] = tf2dXY(c, v, g);
          const d = Math.hypot(x - px, y - py) - (i === tf2dSelected ? 2 : 0);
          if (d < bestD) {
            bestD = d;
            best = { i, handle: name };
          }
        }
      });
      if (!best) return;
      tf2dSelected = best.i;
      tf2dDrag = { handle: best.handle, last: tf2dFromXY(c, px, py) };
      c.setPointerCapture(e.pointerId);
      dragging = true;
      syncTf2dControls();
      drawTf2d();
    });
    c.addEventListener("pointermove", (e) => {
      if (!tf2dDrag) return;
      const [v, g] = tf2dFromXY(c, ...pos(e));
      const dv = v - tf2dDrag.last[0], dg = g - tf2dDrag.last[1];
      tf2dDrag.last = [v, g];
      const p = primitives()[tf2dSelected];
      const G = gradientTop(), clampG = (x) => Math.min(Math.max(x, 0), G);
      if (tf2dDrag.handle === "move") {
        if (p.kind === "box") {
          p.value = [p.value[0] + dv, p.value[1] + dv];
          const gr = p.gradient || [0, G];
          const d = Math.min(Math.max(dg, -gr[0]), G - gr[1]);
          p.gradient = [gr[0] + d, gr[1] + d];
        } else if (p.kind === "triangle") {
          p.value += dv;
        } else {
          p.center = [p.center[0] + dv, clampG(p.center[1] + dg)];
        }
      } else if (p.kind === "box") {
        const gr = p.gradient || [0, G];
        p.value = [p.value[0], Math.max(p.value[1] + dv, p.value[0] + 1e-6 * tf2dUnit())];
        p.gradient = [gr[0], Math.max(clampG(gr[1] + dg), gr[0] + 1e-6 * G)];
      } else if (p.kind === "triangle") {
        p.width = Math.max(p.width + 2 * dv, 1e-6 * tf2dUnit());
        p.gradient = [p.gradient[0], Math.max(clampG(p.gradient[1] + dg), p.gradient[0] + 1e-6 * G)];
      } else {
        p.sigma = [Math.max(p.sigma[0] + dv, 1e-6 * tf2dUnit()), Math.max(p.sigma[1] + dg, 1e-6 * G)];
      }
      drawTf2d();
      applyTf(true, true);
    });
    const end = () => {
      if (!tf2dDrag) return;
      tf2dDrag = null;
      dragging = false;
      applyTf(true, false);
    };
    c.addEventListener("pointerup", end);
    c.addEventListener("pointercancel", end);
    syncTf2dControls();
    drawTf2d();
  }
  // For the browser tests: a handle of primitive i in page coordinates.
  api.tf2dHandle = (i, name) => {
    const c = $("tf2d"), r = c.getBoundingClientRect();
    const [v, g] = tf2dHandles(primitives()[i])[name];
    const [x, y] = tf2dXY(c, v, g);
    return { x: r.left + (x * r.width) / c.width, y: r.top + (y * r.height) / c.height };
  };
