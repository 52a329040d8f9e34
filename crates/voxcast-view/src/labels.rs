//! The label panel's side of the server: what the page is told of the labels (the ids
//! present, their resolved styles) and how a page's label styles join the server's scene
//! (the page restyles; the label file stays the one the viewer was started with).

use std::sync::Arc;

use serde_json::json;
use voxcast::label::{LabelMap, LabelTable, LabelsSpec};
use voxcast::{Scene, Volume};

/// The most label entries one page message may carry (checked with the message).
pub const MAX_ENTRIES: usize = 4096;

/// The label map of `scene` on `volume`: the attached file's, or the volume itself when
/// `labels.source` is absent. `None` without labels (or when the ids cannot be read, which
/// the renderer reports on its own).
fn map_of(scene: &Scene, volume: &Volume) -> Option<Arc<LabelMap>> {
    let spec = scene.labels.as_ref()?;
    match (volume.labels(), &spec.source) {
        (Some(m), _) => Some(m.clone()),
        (None, None) => LabelMap::from_voxels(volume.data(), volume.grid().dims, "volume.source")
            .ok()
            .map(Arc::new),
        (None, Some(_)) => None,
    }
}

/// The `labels` part of the hello message: every id present (label 0 included) with its
/// number of grid points, name and resolved colour, opacity and visibility, so the page can
/// list them; `None` when the scene draws no labels.
pub fn hello(scene: &Scene, volume: &Volume) -> Option<serde_json::Value> {
    let spec = scene.labels.as_ref()?;
    let map = map_of(scene, volume)?;
    let table = LabelTable::new(spec, &map).ok()?;
    let entries = spec.entries_by_id().ok()?;
    let present: Vec<serde_json::Value> = map
        .counts()
        .into_iter()
        .map(|(id, voxels)| {
            let style = table.styles[id as usize];
            let entry = entries.get(&id);
            let visible = entry
                .and_then(|e| e.visible)
                .or_else(|| (id != 0).then_some(spec.default.visible).flatten())
                .unwrap_or(id != 0);
            let opacity = entry
                .and_then(|e| e.opacity)
                .or_else(|| (id != 0).then_some(spec.default.opacity).flatten())
                .unwrap_or(1.0);
            json!({
                "id": id,
                "voxels": voxels,
                "name": entry.and_then(|e| e.name.clone()),
                "color": [style.x, style.y, style.z],
                "opacity": opacity,
                "visible": visible,
            })
        })
        .collect();
    Some(json!({ "present": present }))
}

/// The labels a page's state renders with: the page's styles over the server's label file.
/// `None` from the page keeps the server's labels as they are.
pub fn for_view(
    server: Option<&LabelsSpec>,
    page: Option<&LabelsSpec>,
) -> Result<Option<LabelsSpec>, String> {
    match (server, page) {
        (_, None) => Ok(server.cloned()),
        (None, Some(_)) => Err("labels: this viewer was started without a label map \
                                (give one with `voxcast view … --labels FILE`)"
            .into()),
        (Some(server), Some(page)) => {
            let other_file = (page.source.is_some() && page.source != server.source)
                || (page.fetch.is_some() && page.fetch != server.fetch);
            if other_file {
                return Err(
                    "labels.source: the page restyles labels, it does not choose \
                            files (give the label file to `voxcast view --labels`)"
                        .into(),
                );
            }
            let mut spec = page.clone();
            spec.source = server.source.clone();
            spec.fetch = server.fetch.clone();
            Ok(Some(spec))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use voxcast::label::LabelMode;

    fn server() -> LabelsSpec {
        LabelsSpec::new(Some("seg.nrrd".into()), LabelMode::Colorize)
    }

    #[test]
    fn the_page_restyles_but_keeps_the_servers_file() {
        let mut page = LabelsSpec::new(None, LabelMode::Outline);
        page.unit_distance = 2.0;
        let s = server();
        let got = for_view(Some(&s), Some(&page)).unwrap().unwrap();
        assert_eq!(got.source.as_deref(), Some("seg.nrrd"));
        assert_eq!(got.mode, LabelMode::Outline);
        assert_eq!(got.unit_distance, 2.0);
        assert_eq!(for_view(Some(&s), None).unwrap(), Some(s.clone()));
    }

    #[test]
    fn a_page_cannot_name_files_or_add_labels() {
        let page = LabelsSpec::new(Some("/etc/passwd".into()), LabelMode::Labels);
        let e = for_view(Some(&server()), Some(&page)).unwrap_err();
        assert!(e.contains("labels.source"), "{e}");
        let e = for_view(None, Some(&LabelsSpec::new(None, LabelMode::Labels))).unwrap_err();
        assert!(e.contains("without a label map"), "{e}");
    }

    #[test]
    fn hello_lists_the_ids_present_with_their_styles() {
        let ids = vec![0u8, 0, 1, 1, 1, 3, 3, 0];
        let grid = voxcast::Grid::new([4, 2, 1], [1.0; 3], [0.0; 3]).unwrap();
        let volume = Volume::from_vec(grid, ids).unwrap();
        let mut scene: Scene =
            serde_json::from_value(json!({"volume": {"source": "sphere"}})).unwrap();
        let mut spec = LabelsSpec::new(None, LabelMode::Labels);
        spec.entries.insert(
            "3".into(),
            voxcast::label::LabelStyle {
                name: Some("lesion".into()),
                color: Some([1.0, 0.5, 0.0]),
                opacity: Some(0.25),
                visible: Some(false),
            },
        );
        scene.labels = Some(spec);
        let h = hello(&scene, &volume).unwrap();
        let present = h["present"].as_array().unwrap();
        let ids: Vec<u64> = present.iter().map(|p| p["id"].as_u64().unwrap()).collect();
        assert_eq!(ids, [0, 1, 3]);
        let voxels: Vec<u64> = present
            .iter()
            .map(|p| p["voxels"].as_u64().unwrap())
            .collect();
        assert_eq!(voxels, [3, 3, 2]);
        assert_eq!(present[0]["visible"], false);
        assert_eq!(present[1]["visible"], true);
        assert_eq!(present[2]["name"], "lesion");
        assert_eq!(present[2]["visible"], false);
        assert_eq!(present[2]["opacity"], 0.25);
        assert_eq!(present[2]["color"][1].as_f64().unwrap(), 0.5);
    }
}
