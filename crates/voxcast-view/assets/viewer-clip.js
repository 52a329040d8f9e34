// voxcast view, part of the page's one script (assets.rs inlines it after viewer-labels.js,
// inside viewer.js's closure, whose state it shares): clipping in the 3D view — a crop box
// whose six faces are dragged by their handles, and a clipping plane moved by its centre
// handle and turned by its arrow's tip. They edit `state.render.clip` (the scene's key:
// world coordinates, a plane keeping n·p + d ≥ 0) and are drawn over the frame with the
// camera the server placed for it (each frame's header carries it).
  // ---------- clipping widgets ----------
  let frameCamera = null; // the placed camera of the frame on screen
  let clipDrag = null; // { kind: "face"|"plane"|"tip", axis, side, last: {x, y} }
  const HANDLE_PX = 7;
  function clipState() {
    const r = state.render;
    r.clip = r.clip || { cut_faces: false, cut_face_width: 1 };
    return r.clip;
  }
  // World point → CSS pixels over the view canvas (null behind the eye).
  function toScreen(p) {
    const cam = frameCamera;
    if (!cam) return null;
    const c = $("view"), rect = c.getBoundingClientRect();
    const d = V.sub(p, cam.eye);
    let u = V.dot(d, cam.right), v = V.dot(d, cam.up);
    if (cam.projection === "perspective") {
      const z = V.dot(d, cam.forward);
      if (z <= 1e-9) return null;
      u /= z;
      v /= z;
    }
    const hh = cam.half_height, hw = (hh * cam.width) / cam.height;
    return { x: ((u + hw) / (2 * hw)) * rect.width, y: ((hh - v) / (2 * hh)) * rect.height };
  }
  // World units per CSS pixel at point p, across the view (for dragging in the view plane).
  function worldPerPixel(p) {
    const cam = frameCamera, rect = $("view").getBoundingClientRect();
    const depth = cam.projection === "perspective" ? V.dot(V.sub(p, cam.eye), cam.forward) : 1;
    return (2 * cam.half_height * depth) / rect.height;
  }
  // How far the mouse moved along the world direction `axis` from point p (world units).
  function alongAxis(p, axis, dx, dy) {
    const a = toScreen(p), b = toScreen(V.add(p, axis));
    if (!a || !b) return 0;
    const sx = b.x - a.x, sy = b.y - a.y, n2 = sx * sx + sy * sy;
    return n2 < 1e-6 ? 0 : (dx * sx + dy * sy) / n2;
  }
  const AXES = [[1, 0, 0], [0, 1, 0], [0, 0, 1]];
  function cropBounds() {
    const crop = state.render.clip && state.render.clip.crop;
    return crop ? crop.bounds : null;
  }
  function faceCentre(b, axis, side) {
    const p = [(b[0] + b[1]) / 2, (b[2] + b[3]) / 2, (b[4] + b[5]) / 2];
    p[axis] = b[2 * axis + side];
    return p;
  }
  function planeGeometry() {
    const planes = state.render.clip && state.render.clip.planes;
    if (!planes || !planes.length) return null;
    const [nx, ny, nz, d] = planes[0];
    const n = V.norm([nx, ny, nz]), len = Math.hypot(nx, ny, nz);
    const c = centre();
    // The plane's point nearest the volume's centre, and its arrow's tip.
    const origin = V.sub(c, V.mul(n, V.dot(n, c) + d / len));
    return { n, origin, tip: V.add(origin, V.mul(n, 0.2 * diagonal())) };
  }
  // The handles on screen: [{kind, axis, side, x, y}].
  function clipHandles() {
    const out = [];
    const b = cropBounds();
    if (b && $("crop-handles").checked) {
      for (let axis = 0; axis < 3; axis++) {
        for (let side = 0; side < 2; side++) {
          const s = toScreen(faceCentre(b, axis, side));
          if (s) out.push({ kind: "face", axis, side, ...s });
        }
      }
    }
    const pg = planeGeometry();
    if (pg) {
      const o = toScreen(pg.origin), t = toScreen(pg.tip);
      if (o) out.push({ kind: "plane", ...o });
      if (t) out.push({ kind: "tip", ...t });
    }
    return out;
  }
  function drawClip() {
    const overlay = $("view-overlay"), c = $("view");
    const rect = c.getBoundingClientRect();
    overlay.width = Math.round(rect.width);
    overlay.height = Math.round(rect.height);
    const g = overlay.getContext("2d");
    g.clearRect(0, 0, overlay.width, overlay.height);
    if (!frameCamera) return;
    const line = (a, b) => {
      const p = toScreen(a), q = toScreen(b);
      if (!p || !q) return;
      g.beginPath();
      g.moveTo(p.x, p.y);
      g.lineTo(q.x, q.y);
      g.stroke();
    };
    const b = cropBounds();
    if (b && $("crop-handles").checked) {
      g.strokeStyle = "rgba(255, 200, 0, 0.8)";
      g.lineWidth = 1;
      const corner = (i) => [b[i & 1], b[2 + ((i >> 1) & 1)], b[4 + ((i >> 2) & 1)]];
      for (let i = 0; i < 8; i++) {
        for (const bit of [1, 2, 4]) if (!(i & bit)) line(corner(i), corner(i | bit));
      }
    }
    const pg = planeGeometry();
    if (pg) {
      g.strokeStyle = "rgba(0, 220, 255, 0.9)";
      g.lineWidth = 2;
      line(pg.origin, pg.tip);
      // The plane's outline: a square of the volume's diagonal around its centre point.
      const helper = Math.abs(pg.n[0]) < 0.9 ? [1, 0, 0] : [0, 1, 0];
      const e1 = V.norm(V.cross(pg.n, helper)), e2 = V.cross(pg.n, e1);
      const r = 0.35 * diagonal();
      const sq = [[1, 1], [-1, 1], [-1, -1], [1, -1]].map(([a, c2]) => V.add(pg.origin, V.add(V.mul(e1, a * r), V.mul(e2, c2 * r))));
      g.lineWidth = 1;
      for (let i = 0; i < 4; i++) line(sq[i], sq[(i + 1) % 4]);
    }
    for (const h of clipHandles()) {
      g.fillStyle = h.kind === "face" ? "rgba(255, 200, 0, 0.95)" : "rgba(0, 220, 255, 0.95)";
      g.beginPath();
      g.arc(h.x, h.y, HANDLE_PX - 2, 0, 2 * Math.PI);
      g.fill();
    }
  }
  function onClipFrame(h) {
    if (h.camera) frameCamera = h.camera;
    drawClip();
  }
  function clipPointerDown(e) {
    const rect = $("view").getBoundingClientRect();
    const x = e.clientX - rect.left, y = e.clientY - rect.top;
    const hit = clipHandles().find((h) => Math.hypot(h.x - x, h.y - y) <= HANDLE_PX + 2);
    if (!hit) return;
    // A handle, not the view: no orbit.
    e.stopPropagation();
    e.preventDefault();
    $("view-wrap").setPointerCapture(e.pointerId);
    clipDrag = { ...hit, pointer: e.pointerId, last: { x: e.clientX, y: e.clientY } };
    dragging = true;
  }
  function clipPointerMove(e) {
    if (!clipDrag || e.pointerId !== clipDrag.pointer) return;
    const dx = e.clientX - clipDrag.last.x, dy = e.clientY - clipDrag.last.y;
    clipDrag.last = { x: e.clientX, y: e.clientY };
    if (dx === 0 && dy === 0) return;
    const clip = clipState();
    if (clipDrag.kind === "face") {
      const b = clip.crop.bounds, { axis, side } = clipDrag;
      const [lo, hi] = hello.volume.bounds;
      const gap = (hi[axis] - lo[axis]) * 0.01;
      const moved = b[2 * axis + side] + alongAxis(faceCentre(b, axis, side), AXES[axis], dx, dy);
      b[2 * axis + side] = side === 0
        ? Math.min(Math.max(moved, lo[axis]), b[2 * axis + 1] - gap)
        : Math.max(Math.min(moved, hi[axis]), b[2 * axis] + gap);
    } else {
      const pg = planeGeometry();
      let n = pg.n, origin = pg.origin;
      if (clipDrag.kind === "plane") {
        origin = V.add(origin, V.mul(n, alongAxis(origin, n, dx, dy)));
      } else {
        const cam = frameCamera, k = worldPerPixel(pg.tip);
        const tip = V.add(pg.tip, V.add(V.mul(cam.right, dx * k), V.mul(cam.up, -dy * k)));
        n = V.norm(V.sub(tip, origin));
      }
      clip.planes[0] = [n[0], n[1], n[2], -V.dot(n, origin)];
    }
    drawClip();
    requestRender(true);
  }
  function clipPointerUp(e) {
    if (!clipDrag || e.pointerId !== clipDrag.pointer) return;
    clipDrag = null;
    dragging = false;
    requestRender(false);
  }
  function buildClip() {
    const wrap = $("view-wrap");
    // Capture phase: a handle under the pointer takes the drag before the view's orbit does.
    wrap.addEventListener("pointerdown", clipPointerDown, true);
    wrap.addEventListener("pointermove", clipPointerMove, true);
    wrap.addEventListener("pointerup", clipPointerUp, true);
    wrap.addEventListener("pointercancel", clipPointerUp, true);
    const [lo, hi] = hello.volume.bounds;
    const crop = $("crop");
    crop.checked = !!cropBounds();
    crop.addEventListener("change", () => {
      const clip = clipState();
      if (crop.checked) clip.crop = { space: "world", bounds: [lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]] };
      else delete clip.crop;
      drawClip();
      requestRender(false);
    });
    $("crop-handles").addEventListener("change", drawClip);
    const plane = $("clip-plane");
    plane.checked = !!planeGeometry();
    plane.addEventListener("change", () => {
      const clip = clipState();
      if (plane.checked) {
        // Through the centre at 45° to the view: the near right part is cut away, the cut
        // face is seen obliquely and the arrow (the kept side) points across the view.
        const n = frameCamera ? V.norm(V.add(frameCamera.forward, frameCamera.right)) : [0, 0, 1];
        clip.planes = [[n[0], n[1], n[2], -V.dot(n, centre())]];
      } else {
        clip.planes = [];
      }
      drawClip();
      requestRender(false);
    });
    $("plane-to-view").addEventListener("click", () => {
      if (!frameCamera || !planeGeometry()) return;
      const n = frameCamera.forward, o = planeGeometry().origin;
      clipState().planes[0] = [n[0], n[1], n[2], -V.dot(n, o)];
      drawClip();
      requestRender(false);
    });
    bind("cut-faces", (e) => (e.checked = !!(state.render.clip && state.render.clip.cut_faces)),
      (e) => (clipState().cut_faces = e.checked), "change");
  }
  // For the browser tests: the handles' positions in page coordinates.
  api.clipHandles = () => {
    const rect = $("view").getBoundingClientRect();
    return clipHandles().map((h) => ({ ...h, x: h.x + rect.left, y: h.y + rect.top }));
  };
