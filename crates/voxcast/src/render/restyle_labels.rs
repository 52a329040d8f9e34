//! Restyling a renderer's labels in place: what a label panel calls on every edit.

use super::Renderer;
use crate::error::{Error, Result};
use crate::label::{LabelState, LabelsSpec};

impl Renderer {
    /// Restyles the labels (colours, opacities, visibility, mode, interpolation) over the
    /// same label map: the tables and the occupancy are rebuilt, the ids stay. The label
    /// file cannot change here (`labels.source` and `labels.fetch` must be the renderer's),
    /// nor can labels come or go: a new file means a new renderer.
    pub fn set_labels(&mut self, spec: LabelsSpec) -> Result<()> {
        let Some(current) = self.scene.labels.as_ref() else {
            return Err(Error::invalid(
                "labels",
                "this renderer was prepared without labels: open the scene with them",
            ));
        };
        if spec.source != current.source || spec.fetch != current.fetch {
            return Err(Error::invalid(
                "labels.source",
                "the label file must stay the one the renderer was prepared with",
            ));
        }
        let mut scene = self.scene.clone();
        scene.labels = Some(spec);
        scene.validate()?;
        self.labels = LabelState::resolve(&scene, &self.volume)?;
        self.tf = scene.render_transfer_function()?;
        self.scene = scene;
        self.reclassify();
        Ok(())
    }
}
