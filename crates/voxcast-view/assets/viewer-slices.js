// voxcast view, part of the page's one script (assets.rs inlines it after viewer-tf.js, inside
// viewer.js's closure, whose state it shares): the axial, coronal and sagittal slices, the crosshair and the probe.
  // ---------- slices and probe ----------
  const PLANES = ["axial", "coronal", "sagittal"];
  const sliceImages = {};
  function requestSlices() {
    send({ type: "slices", id: nextId++, point: crosshair, window: sliceWindow });
  }
  async function onSlice(h, bytes) {
    const img = await createImageBitmap(new Blob([bytes], { type: "image/png" }));
    sliceImages[h.plane] = { h, img };
    api.slices[h.plane] = h;
    drawSlices();
  }
  // Each slice's layout on its canvas: fitted, aspect from the spacing; coronal and
  // sagittal drawn with superior up.
  function sliceLayout(plane) {
    const s = sliceImages[plane];
    if (!s) return null;
    const c = $("slice-" + plane);
    const sp = hello.volume.spacing;
    const [ca, ra] = s.h.axes;
    const w = s.h.width * sp[ca], h = s.h.height * sp[ra];
    const k = Math.min(c.width / w, c.height / h);
    const dw = w * k, dh = h * k;
    return { s, c, ca, ra, x0: (c.width - dw) / 2, y0: (c.height - dh) / 2, dw, dh, flip: plane !== "axial" };
  }
  function drawSlices() {
    for (const plane of PLANES) {
      const L = sliceLayout(plane);
      if (!L) continue;
      const g = L.c.getContext("2d");
      g.fillStyle = "#000";
      g.fillRect(0, 0, L.c.width, L.c.height);
      g.imageSmoothingEnabled = $("linear-slices").checked;
      g.save();
      if (L.flip) {
        g.translate(0, L.c.height);
        g.scale(1, -1);
      }
      g.drawImage(L.s.img, L.x0, L.y0, L.dw, L.dh);
      g.restore();
      // The crosshair.
      const [cx, cy] = voxelToCanvas(L, crosshair[L.ca], crosshair[L.ra]);
      g.strokeStyle = "rgba(255,200,60,0.8)";
      g.beginPath();
      g.moveTo(cx, L.y0);
      g.lineTo(cx, L.y0 + L.dh);
      g.moveTo(L.x0, cy);
      g.lineTo(L.x0 + L.dw, cy);
      g.stroke();
    }
  }
  function voxelToCanvas(L, col, row) {
    const x = L.x0 + ((col + 0.5) / L.s.h.width) * L.dw;
    let y = L.y0 + ((row + 0.5) / L.s.h.height) * L.dh;
    if (L.flip) y = L.c.height - y;
    return [x, y];
  }
  function canvasToVoxel(L, e) {
    const r = L.c.getBoundingClientRect();
    const px = ((e.clientX - r.left) * L.c.width) / r.width;
    let py = ((e.clientY - r.top) * L.c.height) / r.height;
    if (L.flip) py = L.c.height - py;
    const col = Math.floor(((px - L.x0) / L.dw) * L.s.h.width);
    const row = Math.floor(((py - L.y0) / L.dh) * L.s.h.height);
    if (col < 0 || row < 0 || col >= L.s.h.width || row >= L.s.h.height) return null;
    const p = crosshair.slice();
    p[L.ca] = col;
    p[L.ra] = row;
    return p;
  }
  let probeAt = 0;
  function setupSlices() {
    for (const plane of PLANES) {
      const c = $("slice-" + plane);
      const at = (e) => {
        const L = sliceLayout(plane);
        return L && canvasToVoxel(L, e);
      };
      c.addEventListener("pointerdown", (e) => {
        const p = at(e);
        if (!p) return;
        crosshair = p;
        requestSlices();
        send({ type: "probe", id: nextId++, point: p });
      });
      c.addEventListener("pointermove", (e) => {
        const p = at(e);
        const now = performance.now();
        if (!p || now - probeAt < 30) return;
        probeAt = now;
        send({ type: "probe", id: nextId++, point: p });
      });
    }
  }
  function onProbe(m) {
    api.probe = m;
    const f = (v) => v.toFixed(1);
    $("probe").textContent =
      `voxel (${m.index.join(", ")}) value ${+m.value.toPrecision(6)} · LPS (${m.lps.map(f).join(", ")}) mm`;
  }

