//! The page: `assets/index.html` with `assets/viewer.css` and `assets/viewer.js` inlined,
//! all compiled into the binary (no files are read at run time, no Node.js is needed).

const HTML: &str = include_str!("../assets/index.html");
const CSS: &str = include_str!("../assets/viewer.css");
const JS: &str = include_str!("../assets/viewer.js");

/// The page as served: one HTML document holding its style and script.
pub fn page() -> String {
    HTML.replace("/*VIEWER_CSS*/", CSS)
        .replace("/*VIEWER_JS*/", JS)
}
