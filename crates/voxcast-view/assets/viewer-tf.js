// voxcast view, part of the page's one script (assets.rs inlines it where viewer.js says, inside
// viewer.js's closure, whose state it shares): the transfer-function editor — histogram,
// opacity curve, colour map, presets, shift.
  // ---------- transfer-function editor ----------
  const COLORMAPS = {
    grayscale: [[0, 0, 0], [1, 1, 1]],
    viridis: [[0.267, 0.005, 0.329], [0.229, 0.322, 0.546], [0.128, 0.567, 0.551], [0.369, 0.789, 0.383], [0.993, 0.906, 0.144]],
    "ct-bone": [[0, 0, 0], [0.55, 0.2, 0.15], [0.9, 0.55, 0.4], [1, 0.92, 0.8], [1, 1, 1]],
    "ct-soft-tissue": [[0.3, 0.1, 0.05], [0.75, 0.35, 0.25], [0.95, 0.7, 0.55], [1, 0.95, 0.85]],
    "cool-warm": [[0.23, 0.3, 0.75], [0.55, 0.69, 1.0], [0.87, 0.87, 0.87], [0.96, 0.6, 0.49], [0.71, 0.02, 0.15]],
    hot: [[0, 0, 0], [0.9, 0, 0], [1, 0.8, 0], [1, 1, 1]],
  };
  // A select's options: "—", then the items without a group, then one optgroup per group
  // (an imported file). Built with textContent: names from files are not markup.
  function fillList(sel, items) {
    sel.textContent = "";
    const option = (value, text, title) => {
      const o = document.createElement("option");
      o.value = value;
      o.textContent = text;
      if (title) o.title = title;
      return o;
    };
    sel.append(option("", "—"));
    const groups = new Map();
    for (const it of items) {
      const o = option(it.name, it.name, it.title);
      if (!it.group) {
        sel.append(o);
        continue;
      }
      if (!groups.has(it.group)) {
        const g = document.createElement("optgroup");
        g.label = it.group;
        groups.set(it.group, g);
        sel.append(g);
      }
      groups.get(it.group).append(o);
    }
  }
  // The built-in colour maps, then the imported ones (ParaView's, from --preset-file).
  function colormapList() {
    const own = Object.keys(COLORMAPS).map((name) => ({ name }));
    const imported = (hello.colormaps || []).filter((m) => !COLORMAPS[m.name]);
    return own.concat(imported.map((m) => ({ name: m.name, group: m.source })));
  }
  // A colour map as (t in [0, 1], colour) stops: built-in maps are evenly spaced colours,
  // imported ones carry their positions.
  function colormapStops(name) {
    const own = COLORMAPS[name];
    if (own) return own.map((c, i) => [i / (own.length - 1), c]);
    const m = (hello.colormaps || []).find((q) => q.name === name);
    return m ? m.points : [[0, [0, 0, 0]], [1, [1, 1, 1]]];
  }
  // An imported Slicer preset brings its lighting and interpolation, as choosing it in
  // Slicer does; the controls follow.
  function presetLighting(p) {
    if (!p || !p.shading) return;
    const sh = state.render.shading;
    for (const k of ["enabled", "ambient", "diffuse", "specular", "shininess"]) sh[k] = p.shading[k];
    $("shading").checked = sh.enabled;
    for (const k of ["ambient", "diffuse", "specular"]) $(k).value = sh[k];
    if (p.interpolation) {
      state.render.interpolation = p.interpolation;
      $("interpolation").value = p.interpolation;
    }
  }
  const tfPad = 6;
  function tfXY(canvas, x, a) {
    return [tfPad + x * (canvas.width - 2 * tfPad), canvas.height - tfPad - a * (canvas.height - 2 * tfPad)];
  }
  function tfFromXY(canvas, px, py) {
    const x = (px - tfPad) / (canvas.width - 2 * tfPad);
    const a = (canvas.height - tfPad - py) / (canvas.height - 2 * tfPad);
    return [Math.min(1, Math.max(0, x)), Math.min(1, Math.max(0, a))];
  }
  function drawTf() {
    const c = $("tf");
    const g = c.getContext("2d");
    g.clearRect(0, 0, c.width, c.height);
    // Histogram, log scale.
    const counts = tfHistogram().counts;
    const top = Math.log1p(Math.max(...counts));
    g.fillStyle = "#3a4050";
    const bw = (c.width - 2 * tfPad) / counts.length;
    counts.forEach((n, i) => {
      const h = (Math.log1p(n) / top) * (c.height - 2 * tfPad);
      g.fillRect(tfPad + i * bw, c.height - tfPad - h, Math.ceil(bw), h);
    });
    // The curve as sent (shifted), points as edited.
    const s = shift * tfSpan();
    g.strokeStyle = "#e8e8f0";
    g.lineWidth = 1.5;
    g.beginPath();
    baseTf.opacity.forEach(([p, a], i) => {
      const [x, y] = tfXY(c, toX(p + s), a);
      i ? g.lineTo(x, y) : g.moveTo(x, y);
    });
    g.stroke();
    baseTf.opacity.forEach(([p, a], i) => {
      const [x, y] = tfXY(c, toX(p + s), a);
      g.fillStyle = i === tfDrag ? "#ffd060" : "#7ab";
      g.fillRect(x - 4, y - 4, 8, 8);
    });
    // Colour bar with its points.
    const b = $("tf-colors");
    const gb = b.getContext("2d");
    for (let px = 0; px < b.width; px++) {
      const x = (px - tfPad) / (b.width - 2 * tfPad);
      gb.fillStyle = cssColor(colorAt(fromX(x) - s));
      gb.fillRect(px, 0, 1, b.height);
    }
    baseTf.color.forEach(([p]) => {
      const x = tfXY(b, toX(p + s), 0)[0];
      gb.strokeStyle = "#fff";
      gb.strokeRect(x - 3, 2, 6, b.height - 4);
    });
  }
  function colorAt(p) {
    const pts = baseTf.color;
    if (p <= pts[0][0]) return pts[0][1];
    for (let i = 1; i < pts.length; i++) {
      const [p0, c0] = pts[i - 1], [p1, c1] = pts[i];
      if (p <= p1) {
        const t = p1 > p0 ? (p - p0) / (p1 - p0) : 1;
        return c0.map((v, k) => v + (c1[k] - v) * t);
      }
    }
    return pts[pts.length - 1][1];
  }
  let tfDrag = null;
  function nearestPoint(canvas, points, px, py, withY) {
    const s = shift * tfSpan();
    let best = null, bestD = 8;
    points.forEach(([p, a], i) => {
      const [x, y] = tfXY(canvas, toX(p + s), withY ? a : 0);
      const d = withY ? Math.hypot(x - px, y - py) : Math.abs(x - px);
      if (d < bestD) {
        bestD = d;
        best = i;
      }
    });
    return best;
  }
  function sortPoints(points, i) {
    const moved = points[i];
    points.sort((a, b) => a[0] - b[0]);
    return points.indexOf(moved);
  }
  function setupTfEditor() {
    const c = $("tf");
    const pos = (e) => {
      const r = c.getBoundingClientRect();
      return [((e.clientX - r.left) * c.width) / r.width, ((e.clientY - r.top) * c.height) / r.height];
    };
    const s = () => shift * tfSpan();
    c.addEventListener("contextmenu", (e) => e.preventDefault());
    c.addEventListener("pointerdown", (e) => {
      const [px, py] = pos(e);
      const pts = baseTf.opacity;
      let i = nearestPoint(c, pts, px, py, true);
      if (e.button === 2) {
        if (i !== null && pts.length > 1) {
          pts.splice(i, 1);
          applyTf();
        }
        return;
      }
      if (i === null) {
        const [x, a] = tfFromXY(c, px, py);
        pts.push([fromX(x) - s(), a]);
        i = sortPoints(pts, pts.length - 1);
        applyTf(true, true);
      }
      tfDrag = i;
      c.setPointerCapture(e.pointerId);
      dragging = true;
    });
    c.addEventListener("pointermove", (e) => {
      if (tfDrag === null) return;
      const [px, py] = pos(e);
      const [x, a] = tfFromXY(c, px, py);
      baseTf.opacity[tfDrag] = [fromX(x) - s(), a];
      tfDrag = sortPoints(baseTf.opacity, tfDrag);
      applyTf(true, true);
    });
    const end = () => {
      if (tfDrag === null) return;
      tfDrag = null;
      dragging = false;
      applyTf(true, false);
    };
    c.addEventListener("pointerup", end);
    c.addEventListener("pointercancel", end);
    c.addEventListener("dblclick", (e) => {
      const [px, py] = pos(e);
      const i = nearestPoint(c, baseTf.opacity, px, py, true);
      if (i !== null && baseTf.opacity.length > 1) {
        baseTf.opacity.splice(i, 1);
        applyTf();
      }
    });
    // Colour points: drag to move, click to recolour, right click to remove, click
    // between points to add one.
    const b = $("tf-colors");
    const pick = $("color-pick");
    let cDrag = null, moved = false, editing = null;
    b.addEventListener("contextmenu", (e) => e.preventDefault());
    b.addEventListener("pointerdown", (e) => {
      const [px] = [((e.clientX - b.getBoundingClientRect().left) * b.width) / b.getBoundingClientRect().width];
      const pts = baseTf.color;
      const i = nearestPoint(b, pts, px, 0, false);
      if (e.button === 2) {
        if (i !== null && pts.length > 1) {
          pts.splice(i, 1);
          applyTf();
        }
        return;
      }
      if (i === null) {
        const x = tfFromXY(b, px, 0)[0];
        const p = fromX(x) - s();
        pts.push([p, colorAt(p)]);
        editing = sortPoints(pts, pts.length - 1);
        pick.value = hexColor(pts[editing][1]);
        pick.click();
        applyTf();
        return;
      }
      cDrag = i;
      moved = false;
      b.setPointerCapture(e.pointerId);
    });
    b.addEventListener("pointermove", (e) => {
      if (cDrag === null) return;
      const r = b.getBoundingClientRect();
      const x = tfFromXY(b, ((e.clientX - r.left) * b.width) / r.width, 0)[0];
      baseTf.color[cDrag] = [fromX(x) - s(), baseTf.color[cDrag][1]];
      cDrag = sortPoints(baseTf.color, cDrag);
      moved = true;
      applyTf(true, true);
    });
    b.addEventListener("pointerup", () => {
      if (cDrag === null) return;
      if (!moved) {
        editing = cDrag;
        pick.value = hexColor(baseTf.color[cDrag][1]);
        pick.click();
      }
      cDrag = null;
      applyTf(true, false);
    });
    pick.addEventListener("input", () => {
      if (editing === null || !baseTf.color[editing]) return;
      baseTf.color[editing][1] = fromHex(pick.value);
      applyTf(true, true);
    });
    pick.addEventListener("change", () => applyTf(true, false));
  }

