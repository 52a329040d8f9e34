//! Lossless skipping under labels: a block (and each of its eight sub-blocks) is marked when
//! one of the grid points its cells touch carries a visible label — both classifications
//! only ever pick a label of the eight grid points around a sample, so a block without one
//! is transparent for the labels. The mode then combines it with the intensity's occupancy:
//! `labels` takes it alone, `colorize` needs both (a sample is drawn only where the
//! transfer function and the label both are), `outline` either.

use rayon::prelude::*;

use super::map::{LabelId, LabelMap};
use super::spec::LabelMode;
use crate::accel::{Occupancy, BLOCK, SUB};
use crate::with_label_ids;

/// Per block, bit sx + 2·sy + 4·sz set when that sub-block's grid points hold a visible
/// label (`visible[id]`), on the block grid of [`crate::accel::Macrocells`].
pub fn label_masks(map: &LabelMap, visible: &[bool]) -> ([usize; 3], Vec<u8>) {
    with_label_ids!(map, |ids| masks(ids, map.dims(), visible))
}

fn masks<T: LabelId>(ids: &[T], dims: [usize; 3], visible: &[bool]) -> ([usize; 3], Vec<u8>) {
    let cells = [0, 1, 2].map(|a| dims[a].saturating_sub(1).max(1));
    let blocks = [0, 1, 2].map(|a| cells[a].div_ceil(BLOCK));
    let [bx, by, bz] = blocks;
    let shown = |id: usize| visible.get(id).copied().unwrap_or(false);
    let masks = (0..bx * by * bz)
        .into_par_iter()
        .map(|b| {
            let c = [b % bx, (b / bx) % by, b / (bx * by)];
            (0..8usize)
                .filter(|&s| {
                    let sc = [s & 1, (s >> 1) & 1, s >> 2];
                    let first = |a: usize| c[a] * BLOCK + sc[a] * SUB;
                    if (0..3).any(|a| first(a) >= cells[a]) {
                        return false;
                    }
                    // A sub-block's cells span grid points first..=first + SUB.
                    let last = |a: usize| (first(a) + SUB).min(dims[a] - 1);
                    (first(2)..=last(2)).any(|k| {
                        (first(1)..=last(1)).any(|j| {
                            let row = dims[0] * (j + dims[1] * k);
                            ids[row + first(0)..=row + last(0)]
                                .iter()
                                .any(|id| shown(id.index()))
                        })
                    })
                })
                .fold(0u8, |m, s| m | 1 << s)
        })
        .collect();
    (blocks, masks)
}

/// `intensity` (the transfer function's occupancy on the same block grid) combined with the
/// labels' sub-block masks as `mode` needs.
pub fn combine(intensity: Occupancy, labels: &[u8], mode: LabelMode) -> Occupancy {
    let [bx, by, _] = intensity.blocks;
    let masks: Vec<u8> = labels
        .iter()
        .enumerate()
        .map(|(b, &l)| {
            let t = intensity.mask(b % bx, (b / bx) % by, b / (bx * by));
            let t = if intensity.flags[b] != 0 { t } else { 0 };
            match mode {
                LabelMode::Labels => l,
                LabelMode::Colorize => l & t,
                LabelMode::Outline => l | t,
            }
        })
        .collect();
    Occupancy {
        blocks: intensity.blocks,
        flags: masks.iter().map(|&m| (m != 0) as u8).collect(),
        distances: Vec::new(),
        masks,
        cell_mask: None,
    }
}
