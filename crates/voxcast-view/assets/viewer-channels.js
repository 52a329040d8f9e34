// voxcast view, part of the page's one script (assets.rs inlines it after viewer-labels.js,
// inside viewer.js's closure, whose state it shares): the channel list of a multi-channel
// volume — per channel its visibility and a button that puts its transfer function into the
// editor. The editor then edits `state.channels[channel].transfer_function` (its histogram
// and value range are that channel's); the files stay the server's.
  // ---------- channels ----------
  // The channel the editor shows, or null for a single-channel volume.
  let channel = null;
  // The transfer function the editor edits: the scene's, or the selected channel's.
  function editedTf() {
    return channel === null ? state.transfer_function : state.channels[channel].transfer_function;
  }
  function setEditedTf(tf) {
    if (channel === null) state.transfer_function = tf;
    else state.channels[channel].transfer_function = tf;
  }
  // The histogram and the value range the editor is drawn over.
  function tfHistogram() {
    return channel === null ? hello.histogram : hello.channels[channel].histogram;
  }
  function channelRange() {
    return channel === null ? hello.volume.range : hello.channels[channel].range;
  }
  // A channel's colour for its swatch: its transfer function's colour at the top of its ramp.
  function channelColour(tf) {
    const c = explicitTf(tf).color || [];
    const last = c.length ? c[c.length - 1][1] : [1, 1, 1];
    return hexColor(last);
  }
  function selectChannel(i) {
    channel = i;
    baseTf = explicitTf(editedTf());
    shift = 0;
    $("shift").value = 0;
    $("shift-out").textContent = "0";
    $("preset").value = "";
    $("gradient-opacity").checked = !!baseTf.gradient_opacity;
    for (const b of $("channel-list").querySelectorAll(".channel-edit")) {
      b.setAttribute("aria-pressed", String(Number(b.dataset.channel) === i));
    }
    drawTf();
  }
  function channelRow(info, i) {
    const row = document.createElement("div");
    row.className = "channel-row";
    row.dataset.channel = String(i);
    const visible = document.createElement("input");
    visible.type = "checkbox";
    visible.className = "channel-visible";
    visible.checked = state.channels[i].visible !== false;
    visible.title = `show ${info.name}`;
    visible.addEventListener("change", () => {
      state.channels[i].visible = visible.checked;
      requestRender(false);
    });
    const edit = document.createElement("button");
    edit.type = "button";
    edit.className = "channel-edit";
    edit.dataset.channel = String(i);
    edit.title = `edit the transfer function of ${info.name}`;
    const swatch = document.createElement("span");
    swatch.className = "channel-swatch";
    swatch.style.background = channelColour(state.channels[i].transfer_function);
    const name = document.createElement("span");
    name.textContent = info.name; // a file's text: never markup
    edit.append(swatch, name);
    edit.addEventListener("click", () => selectChannel(i));
    row.append(visible, edit);
    return row;
  }
  // Shows the list when the volume has channels; the editor starts on channel 0.
  function buildChannels() {
    const panel = $("channel-list");
    channel = null;
    if (!hello.channels || !state.channels) {
      panel.hidden = true;
      return;
    }
    panel.hidden = false;
    panel.textContent = "";
    // Channels composite, each by its 1D function: no 2D editor, no projection modes.
    $("tf2d-panel").hidden = true;
    $("mode").disabled = true;
    $("mode").title = "multi-channel volumes render in composite mode";
    hello.channels.forEach((info, i) => panel.append(channelRow(info, i)));
    selectChannel(0);
  }
  // Keeps the selected channel's swatch in step with its edited colours.
  function refreshChannelSwatch() {
    if (channel === null) return;
    const row = $("channel-list").querySelector(`.channel-row[data-channel="${channel}"] .channel-swatch`);
    if (row) row.style.background = channelColour(editedTf());
  }
  // For the browser tests: which channel the editor shows.
  api.editedChannel = () => channel;
