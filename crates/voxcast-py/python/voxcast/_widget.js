// voxcast's Jupyter widget (anywidget): the viewer page's own script, which _widget.py puts
// above this module, mounted in the widget's element with the kernel's comm as its host.
// The kernel holds the session (voxcast-view's, rendering with the engine); the page's
// messages go to it with model.send, frames and slices come back as custom messages with
// one binary buffer. The `view` trait is the state both sides keep in step.

// Every view of the widget gets every message the kernel sends: each view takes only the
// answers to its own requests (and the errors that name none).
function widgetHost(model) {
  let handler = null;
  let lastSent = null;
  const mine = new Set();
  const ours = (id) => id === null || id === undefined || mine.has(id);
  return {
    open(on) {
      handler = (msg, buffers) => {
        if (msg.kind === "text") {
          const m = JSON.parse(msg.text);
          if (ours(m.id)) on.text(m);
        } else if (msg.kind === "binary" && buffers && buffers.length) {
          const b = buffers[0];
          const buf = b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength);
          const n = new DataView(buf).getUint32(0, true);
          const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 4, n)));
          if (ours(header.id)) on.binary(buf);
        }
      };
      model.on("msg:custom", handler);
      on.text(JSON.parse(model.get("_hello")));
    },
    send(msg) {
      mine.add(msg.id);
      if (mine.size > 2000) mine.delete(mine.values().next().value);
      model.send(msg);
    },
    close() {
      if (handler) model.off("msg:custom", handler);
      handler = null;
    },
    // The kernel's current state, which may have changed since the session's hello.
    initialView(scene) {
      const v = model.get("view");
      return v && v.camera ? JSON.parse(JSON.stringify(v)) : scene;
    },
    viewSettled(state) {
      lastSent = JSON.stringify(state);
      model.set("view", state);
      model.save_changes();
    },
    isEcho(view) {
      return JSON.stringify(view) === lastSent;
    },
  };
}

export default {
  render({ model, el }) {
    let api = null;
    let host = null;
    const mount = () => {
      if (api) api.destroy();
      el.textContent = "";
      const root = document.createElement("div");
      root.className = "voxcast-viewer";
      root.innerHTML = VOXCAST_MARKUP;
      el.appendChild(root);
      host = widgetHost(model);
      api = mountViewer(root, host);
      el.voxcast = api;
    };
    const onView = () => {
      const v = model.get("view");
      if (api && v && !host.isEcho(v)) api.setView(v);
    };
    model.on("change:view", onView);
    model.on("change:_hello", mount);
    mount();
    return () => {
      model.off("change:view", onView);
      model.off("change:_hello", mount);
      if (api) api.destroy();
    };
  },
};
