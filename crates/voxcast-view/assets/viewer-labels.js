// voxcast view, part of the page's one script (assets.rs inlines it after viewer-slices.js,
// inside viewer.js's closure, whose state it shares): the label panel — mode, interpolation,
// and per label its visibility, colour and opacity. Edits go into `state.labels` (the scene's
// `labels` key, minus the file, which stays the server's) and re-render.
  // ---------- labels ----------
  // One entry of `state.labels.entries` (created on first edit, keyed by the id as text).
  function labelEntry(id) {
    const l = state.labels;
    l.entries = l.entries || {};
    return (l.entries[String(id)] = l.entries[String(id)] || {});
  }
  function labelRow(p) {
    const row = document.createElement("div");
    row.className = "label-row";
    row.dataset.id = String(p.id);
    const visible = document.createElement("input");
    visible.type = "checkbox";
    visible.checked = p.visible;
    visible.title = `show label ${p.id}`;
    visible.className = "label-visible";
    visible.addEventListener("change", () => {
      labelEntry(p.id).visible = visible.checked;
      requestRender(false);
    });
    const colour = document.createElement("input");
    colour.type = "color";
    colour.value = hexColor(p.color);
    colour.title = `colour of label ${p.id}`;
    colour.className = "label-color";
    colour.addEventListener("input", () => {
      labelEntry(p.id).color = fromHex(colour.value);
      requestRender(false);
    });
    const opacity = document.createElement("input");
    opacity.type = "range";
    opacity.min = "0";
    opacity.max = "1";
    opacity.step = "0.01";
    opacity.value = String(p.opacity);
    opacity.title = `opacity of label ${p.id}`;
    opacity.className = "label-opacity";
    opacity.addEventListener("input", () => {
      labelEntry(p.id).opacity = +opacity.value;
      requestRender(true);
    });
    opacity.addEventListener("change", () => requestRender(false));
    const name = document.createElement("span");
    name.className = "label-name";
    // Names come from scene files: text, never markup.
    name.textContent = p.name ? `${p.id} ${p.name}` : String(p.id);
    name.title = `${p.voxels} voxels`;
    row.append(visible, colour, name, opacity);
    return row;
  }
  function buildLabels() {
    const panel = $("labels-panel");
    if (!hello.labels || !state.labels) {
      panel.hidden = true;
      return;
    }
    panel.hidden = false;
    const l = state.labels;
    bind("label-mode", (e) => (e.value = l.mode || "colorize"), (e) => (l.mode = e.value), "change");
    bind("label-interpolation", (e) => (e.value = l.interpolation || "smooth"), (e) => (l.interpolation = e.value), "change");
    const list = $("label-list");
    list.textContent = "";
    for (const p of hello.labels.present) list.append(labelRow(p));
  }
  // For the browser tests: a label's row.
  api.labelRow = (id) => $("label-list").querySelector(`.label-row[data-id="${id}"]`);
