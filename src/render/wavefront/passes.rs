//! The packet engine's passes one at a time, for `benches/passes.rs` (not an API to build on:
//! hidden from the docs). [`PassBench`] traces one window of camera rays as a single batch
//! down to a chosen recursion level, then reruns any one pass on that level's batch: each
//! pass reads its inputs and writes its outputs in the scratch, so reruns measure the pass
//! alone (the accumulators only grow).

use super::batches::Scratch;
use super::prepare::Prepared;
use super::shade::{gather_surfaces, light_surfaces};
use super::{begin_tile, camera_batch, spawn_level, trace_and_shade};
use crate::accel::Lanes;
use crate::accel::packet::trace_closest;

/// One level's batch of a window, ready to have its passes timed.
pub struct PassBench<'a, 's, L: Lanes> {
    prep: &'a Prepared<'s>,
    sc: Scratch,
    level: u32,
    _lanes: std::marker::PhantomData<L>,
}

impl<'a, 's, L: Lanes> PassBench<'a, 's, L> {
    /// The camera rays of the window `(x, y, width, height)` (sample 0) as one tile, traced
    /// and shaded level by level until the batch of `level` is current. `None` when no ray
    /// reaches that level.
    pub fn new(prep: &'a Prepared<'s>, window: (u32, u32, u32, u32), level: u32) -> Option<Self> {
        let mut sc = Scratch::default();
        begin_tile(&mut sc, window);
        camera_batch::<L>(prep, &mut sc, window, 0);
        for l in 0..level {
            trace_and_shade::<L>(prep, &mut sc, l, true);
            std::mem::swap(&mut sc.current, &mut sc.next);
            if sc.current.len() == 0 {
                return None;
            }
        }
        // The hits and surfaces of this level, for the passes that read them.
        trace_closest::<L>(&prep.accel, &sc.current.rays, &mut sc.hits);
        gather_surfaces::<L>(prep, &mut sc, level);
        Some(PassBench {
            prep,
            sc,
            level,
            _lanes: std::marker::PhantomData,
        })
    }

    /// Rays in the level's batch.
    pub fn rays(&self) -> usize {
        self.sc.current.len()
    }

    /// Nearest hits of the batch (`accel::packet::trace_closest`).
    pub fn closest(&mut self) {
        trace_closest::<L>(&self.prep.accel, &self.sc.current.rays, &mut self.sc.hits);
    }

    /// Surface records from the hits, with the constant terms (`gather_surfaces`).
    pub fn gather(&mut self) {
        gather_surfaces::<L>(self.prep, &mut self.sc, self.level);
    }

    /// Point light `light`'s shadow rays built, traced from the light and added
    /// (`light_surfaces`: the Phong terms in bulk and the shadow traversal).
    pub fn light(&mut self, light: usize) {
        light_surfaces::<L>(self.prep, &mut self.sc, self.level, light);
    }

    /// The shadow traversal of point light `light` alone, on the shadow batch its last
    /// [`PassBench::light`] built.
    pub fn shadow(&mut self, light: usize) {
        let position = self.prep.scene.lights[light].position;
        let sh = &self.sc.shadow;
        self.prep.shadow_accel[light].trace::<L>(
            &self.prep.accel,
            position,
            &sh.rays,
            &sh.t_min,
            &mut self.sc.blocked,
        );
    }

    /// The next level's rays, regrouped where the renderer regroups them (`spawn_level`).
    pub fn spawn(&mut self) {
        spawn_level::<L>(self.prep, &mut self.sc, self.level);
    }
}
