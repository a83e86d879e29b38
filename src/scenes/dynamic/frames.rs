//! The `dynamic` scene's frames: every `frame_every` steps the nodes'
//! displacements, as f32, handed to the control's frame taker (the
//! service streams them, `service/frames.rs`) and, with `store_frames`,
//! kept for the files (one VTU per frame and a `.pvd` collection, one
//! `.npz` time series). A live frame shows every node up to
//! [`MAX_FRAME_NODES`], above it every k-th node (a subsample, named in the
//! frame); a stored frame holds every node.

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use crate::artifacts::frames::StoredFrame;
use crate::control::{Control, Frame};
use crate::error::{Error, Result};
use crate::network::Network;
use crate::solve::assemble::{DofMap, NONE};

/// Nodes a live frame shows at most (12 bytes each before encoding).
pub const MAX_FRAME_NODES: usize = 65_536;

/// The default byte budget of one event stream's frames (`--max-frame-mib`).
pub const DEFAULT_MAX_FRAME_BYTES: u64 = 1 << 30;

/// Frames a scene may store at most (each a full VTU).
pub const MAX_STORED_FRAMES: usize = 1000;

/// The bytes of one live frame as the service encodes it (base64 of the
/// f32 displacements and, for a subsample, the u32 ids, and the header).
pub fn live_bytes(nodes: usize, dim: usize) -> f64 {
    let shown = nodes.div_ceil(stride(nodes)) as f64;
    let raw = shown * dim as f64 * 4.0 + if stride(nodes) > 1 { shown * 4.0 } else { 0.0 };
    raw * 4.0 / 3.0 + 300.0
}

/// What the frames were, in the result.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct FramesReport {
    pub frame_every: usize,
    /// Frames made (step 0 and every `frame_every`-th).
    pub frames: usize,
    /// The nodes a live frame shows: `all`, or `subsample` (every
    /// `stride`-th node, ids 0, stride, 2 stride, ...).
    pub subset: Cow<'static, str>,
    pub stride: usize,
    pub nodes_shown: usize,
    /// Frames kept for the files (`store_frames`).
    pub stored: usize,
}

/// The live frame's node stride for a network of `nodes`.
pub fn stride(nodes: usize) -> usize {
    nodes.div_ceil(MAX_FRAME_NODES).max(1)
}

/// Frames of a run of `steps` steps, one every `every`: step 0 and each
/// multiple.
pub fn count(steps: usize, every: usize) -> usize {
    steps / every.max(1) + 1
}

/// The refusals only the run can make, when its steps are known: too many
/// frames to store, or live frames over the stream's byte budget.
pub fn check(p: &super::DynamicParams, steps: usize, every: usize, net: &Network) -> Result<()> {
    let frames = count(steps, every);
    let at = format!("{}.frame_every", p.at);
    if p.store_frames && frames > MAX_STORED_FRAMES {
        return Err(Error::invalid(
            at,
            format!(
                "{frames} frames to store, over the {MAX_STORED_FRAMES} a scene keeps: take frame_every at least {}",
                steps / MAX_STORED_FRAMES + 1
            ),
        ));
    }
    let bytes = frames as f64 * live_bytes(net.nodes(), net.dim);
    if bytes > p.max_frame_bytes {
        let fit = (p.max_frame_bytes / live_bytes(net.nodes(), net.dim))
            .floor()
            .max(1.0);
        return Err(Error::invalid(
            at,
            format!(
                "{frames} frames of {:.0} bytes each take {bytes:.3e} bytes, over the {:.3e} an event stream carries (--max-frame-mib): take frame_every at least {}",
                live_bytes(net.nodes(), net.dim),
                p.max_frame_bytes,
                (steps as f64 / fit).floor() as usize + 1
            ),
        ));
    }
    Ok(())
}

/// Makes the frames of a run.
pub struct Recorder<'a> {
    net: &'a Network,
    dofs: &'a DofMap,
    every: usize,
    stride: usize,
    ids: Option<Vec<u32>>,
    live: bool,
    buf: Vec<f32>,
    made: usize,
    pub stored: Vec<StoredFrame>,
    store: bool,
}

impl<'a> Recorder<'a> {
    pub fn new(
        net: &'a Network,
        dofs: &'a DofMap,
        every: usize,
        store: bool,
        ctl: &Control,
    ) -> Self {
        let stride = stride(net.nodes());
        let ids =
            (stride > 1).then(|| (0..net.nodes()).step_by(stride).map(|i| i as u32).collect());
        Recorder {
            net,
            dofs,
            every,
            stride,
            ids,
            live: ctl.wants_frames(),
            buf: Vec::new(),
            made: 0,
            stored: Vec::new(),
            store,
        }
    }

    /// The frame at `step`, if it is one.
    pub fn observe(&mut self, step: usize, time: f64, u: &[f64], ctl: &Control) {
        if self.every == 0 || !step.is_multiple_of(self.every) {
            return;
        }
        self.made += 1;
        let d = self.net.dim;
        let at = |node: usize, c: usize| {
            let f = self.dofs.free[d * node + c];
            if f == NONE {
                0.0
            } else {
                u[f as usize] as f32
            }
        };
        if self.live {
            self.buf.clear();
            for node in (0..self.net.nodes()).step_by(self.stride) {
                for c in 0..d {
                    self.buf.push(at(node, c));
                }
            }
            ctl.frame(&Frame {
                index: step / self.every,
                step,
                time,
                dim: d,
                nodes: self.net.nodes(),
                ids: self.ids.as_deref(),
                displacement: &self.buf,
                subset: if self.stride > 1 { "subsample" } else { "all" },
                stride: self.stride,
            });
        }
        if self.store {
            let mut all = Vec::with_capacity(d * self.net.nodes());
            for node in 0..self.net.nodes() {
                for c in 0..d {
                    all.push(at(node, c));
                }
            }
            self.stored.push(StoredFrame {
                step,
                time,
                displacement: all,
            });
        }
    }

    pub fn report(&self) -> FramesReport {
        FramesReport {
            frame_every: self.every,
            frames: self.made,
            subset: Cow::Borrowed(if self.stride > 1 { "subsample" } else { "all" }),
            stride: self.stride,
            nodes_shown: self.net.nodes().div_ceil(self.stride),
            stored: self.stored.len(),
        }
    }
}
