// voxcast view, the page's own part (assets.rs appends it to the script for the page only):
// the host that carries the page's messages over its WebSocket to `voxcast view`.
// The page's host: its WebSocket to `voxcast view` (with the URL's token), the camera kept
// in the URL's fragment.
function socketHost() {
  const token = new URLSearchParams(location.search).get("token") || "";
  let socket = null;
  return {
    open(on) {
      socket = new WebSocket(`ws://${location.host}/ws?token=${encodeURIComponent(token)}`);
      socket.binaryType = "arraybuffer";
      socket.onmessage = (ev) => (typeof ev.data === "string" ? on.text(JSON.parse(ev.data)) : on.binary(ev.data));
      socket.onclose = () => on.closed("disconnected: reload the page (is `voxcast view` still running?)");
    },
    send(msg) {
      if (socket && socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify(msg));
    },
    close() {
      if (socket) socket.close();
    },
    initialView(scene) {
      const view = JSON.parse(JSON.stringify(scene));
      const m = /(?:^#|&)camera=([^&]*)/.exec(location.hash);
      if (!m) return view;
      try {
        Object.assign(view.camera, JSON.parse(decodeURIComponent(m[1])));
      } catch (e) {
        // A fragment that is not ours: the scene's camera.
      }
      return view;
    },
    viewSettled(state) {
      const hash = "#camera=" + encodeURIComponent(JSON.stringify(state.camera));
      history.replaceState(null, "", location.pathname + location.search + hash);
    },
  };
}
