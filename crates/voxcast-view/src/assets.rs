//! The page: `assets/index.html` with `assets/viewer.css` and the script inlined, all
//! compiled into the binary (no files are read at run time, no Node.js is needed). The
//! script is one closure kept in seven files by concept: `viewer.js` (connection, state,
//! frames, camera, controls), `viewer-tf.js` (the transfer-function editor),
//! `viewer-slices.js` (slices and probe), `viewer-labels.js` (the label panel),
//! `viewer-channels.js` (the channel list), `viewer-clip.js` (the crop box and plane
//! widgets) and `viewer-tf2d.js` (the 2D transfer-function editor), the last six inlined
//! where `viewer.js` names them.
//! The script only defines `mountViewer(root, host)`; the page mounts it on its document
//! with the WebSocket host of `viewer-socket.js`, the Jupyter widget on its own element with
//! the kernel's comm.

const HTML: &str = include_str!("../assets/index.html");
const CSS: &str = include_str!("../assets/viewer.css");
const JS: &str = include_str!("../assets/viewer.js");
const TF_JS: &str = include_str!("../assets/viewer-tf.js");
const SLICES_JS: &str = include_str!("../assets/viewer-slices.js");
const LABELS_JS: &str = include_str!("../assets/viewer-labels.js");
const CHANNELS_JS: &str = include_str!("../assets/viewer-channels.js");
const CLIP_JS: &str = include_str!("../assets/viewer-clip.js");
const TF2D_JS: &str = include_str!("../assets/viewer-tf2d.js");
const SOCKET_JS: &str = include_str!("../assets/viewer-socket.js");

/// The page as served: one HTML document holding its style and script.
pub fn page() -> String {
    HTML.replace("/*VIEWER_CSS*/", CSS)
        .replace("/*VIEWER_JS*/", &format!("{}\n{SOCKET_JS}", script()))
}

/// The viewer's script, whole: defines `mountViewer(root, host)`, starts nothing.
pub fn script() -> String {
    JS.replace("/*VIEWER_TF_JS*/", TF_JS)
        .replace("/*VIEWER_SLICES_JS*/", SLICES_JS)
        .replace("/*VIEWER_LABELS_JS*/", LABELS_JS)
        .replace("/*VIEWER_CHANNELS_JS*/", CHANNELS_JS)
        .replace("/*VIEWER_CLIP_JS*/", CLIP_JS)
        .replace("/*VIEWER_TF2D_JS*/", TF2D_JS)
}

/// The viewer's stylesheet, written for a page of its own (other hosts scope it).
pub fn css() -> &'static str {
    CSS
}

/// The page's HTML, with `/*VIEWER_CSS*/` and `/*VIEWER_JS*/` where style and script go.
pub fn html() -> &'static str {
    HTML
}
