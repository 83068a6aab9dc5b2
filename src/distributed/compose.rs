//! Compositing one pixel's fragments from every rank into the pixel, in `t` order, and
//! merging a rank's adjacent fragments before they are sent.

use super::fragment::{Fragment, Payload};
use crate::base::transfer::TransferFunction;
use crate::integrate::average::{Average, Xray};
use crate::integrate::compositing::{Compositing, Mapped, PixelIntegrator, PixelValue};
use crate::integrate::mip::Mip;
use crate::integrate::Accum;
use crate::render::occlusion::composite_behind;

/// Merge consecutive fragments of one ray that touch (`a.t_out == b.t_in` exactly: the ray
/// left one of the rank's pieces into another of its pieces), composing their payloads, so
/// that fewer are sent. `frags` must be in increasing `t` (as [`super::trace_fragments`]
/// appends them). Returns the new length; the merged fragments are at the front.
pub fn merge_adjacent(frags: &mut [Fragment]) -> usize {
    if frags.is_empty() {
        return 0;
    }
    let mut n = 1;
    for i in 1..frags.len() {
        let b = frags[i];
        let a = &mut frags[n - 1];
        if a.t_out == b.t_in {
            if let Some(p) = join(a.payload, b.payload) {
                a.payload = p;
                a.t_out = b.t_out;
                continue;
            }
        }
        frags[n] = b;
        n += 1;
    }
    n
}

/// `a` followed by `b` (both of one scheme), or `None` when they do not join (an end).
fn join(a: Payload, b: Payload) -> Option<Payload> {
    Some(match (a, b) {
        (
            Payload::Colour {
                rgb: ca,
                transmittance: ta,
                first_hit: ha,
            },
            Payload::Colour {
                rgb: cb,
                transmittance: tb,
                first_hit: hb,
            },
        ) => Payload::Colour {
            rgb: [0, 1, 2].map(|k| ca[k] + ta * cb[k]),
            transmittance: ta * tb,
            first_hit: if ha.is_nan() { hb } else { ha },
        },
        (Payload::Max { max: a, finite: fa }, Payload::Max { max: b, finite: fb }) => {
            Payload::Max {
                max: a.max(b),
                finite: fa || fb,
            }
        }
        (
            Payload::Mean {
                integral: ia,
                length: la,
                first: fa,
            },
            Payload::Mean {
                integral: ib,
                length: lb,
                first: fb,
            },
        ) => Payload::Mean {
            integral: ia + ib,
            length: la + lb,
            first: if fa.is_nan() { fb } else { fa },
        },
        (Payload::OpticalDepth { depth: a }, Payload::OpticalDepth { depth: b }) => {
            Payload::OpticalDepth { depth: a + b }
        }
        // An end (nothing joins it), or two schemes' payloads (one render makes one
        // scheme's): left as they are.
        _ => return None,
    })
}

/// Sort `frags` (every rank's fragments of one pixel) by ray distance.
pub fn sort(frags: &mut [Fragment]) {
    frags.sort_by(|a, b| a.t_in.total_cmp(&b.t_in).then(a.t_out.total_cmp(&b.t_out)));
}

/// The pixel of `frags` (sorted with [`sort`]) under `compositing`: the fragments composed
/// front to back up to the first end (an opaque surface, the depth input, a cap), whose
/// colour is composited behind. The scheme's early termination is applied to the composed
/// fragments: compositing stops after the fragment where the opacity reached it. The depth
/// is NaN (see [`super::Distributed`] for the depth image).
pub fn composite(
    compositing: &Compositing,
    tf: &TransferFunction,
    frags: &[Fragment],
) -> PixelValue {
    let et = compositing.early_termination();
    let mut acc = Accum::default();
    let mut first_hit = f64::NAN;
    let mut mip = Mip::default();
    let mut avg = Average::default();
    let mut xray = Xray::new(tf);
    let mut end: Option<[f64; 4]> = None;
    for f in frags {
        match f.payload {
            Payload::Colour {
                rgb,
                transmittance,
                first_hit: h,
            } => {
                if acc.saturated(et) {
                    continue;
                }
                acc.add(rgb, transmittance);
                if first_hit.is_nan() {
                    first_hit = h;
                }
            }
            Payload::Max { max, finite } => {
                mip.hit = true;
                mip.finite |= finite;
                mip.max = mip.max.max(max);
            }
            Payload::Mean {
                integral,
                length,
                first,
            } => {
                avg.hit = true;
                avg.integral += integral;
                avg.length += length;
                if avg.first.is_none() && !first.is_nan() {
                    avg.first = Some(first);
                }
            }
            Payload::OpticalDepth { depth } => {
                xray.hit = true;
                xray.depth += depth;
            }
            Payload::End { rgba } => {
                end = Some(rgba);
                break;
            }
        }
    }
    let mut p = match compositing {
        Compositing::Mip => Mapped { tf, inner: mip }.finish(),
        Compositing::Average => Mapped { tf, inner: avg }.finish(),
        Compositing::Xray => xray.finish(),
        Compositing::Surfaces { volume, .. } => PixelValue {
            rgba: acc.rgba(),
            value: if *volume { f64::NAN } else { first_hit },
            depth: f64::NAN,
        },
        Compositing::Dvr { .. }
        | Compositing::DvrBackToFront
        | Compositing::DvrPreintegrated { .. }
        | Compositing::DvrRiemann { .. } => PixelValue {
            rgba: acc.rgba(),
            value: f64::NAN,
            depth: f64::NAN,
        },
    };
    if let Some(e) = end {
        p.rgba = composite_behind(p.rgba, e);
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tf() -> TransferFunction {
        TransferFunction::from_points(
            &[[0.0, 0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0, 1.0]],
            1.0,
            crate::base::transfer::OpacityModel::Attenuation,
            "tf",
        )
        .unwrap_or_else(|e| panic!("{e}"))
    }

    fn colour(t0: f64, t1: f64, c: f64, t: f64) -> Fragment {
        Fragment {
            t_in: t0,
            t_out: t1,
            payload: Payload::Colour {
                rgb: [c, 0.0, 0.0],
                transmittance: t,
                first_hit: f64::NAN,
            },
        }
    }

    #[test]
    fn merging_is_compositing() {
        let tf = tf();
        let dvr = Compositing::Dvr {
            early_termination: 1.0,
        };
        let mut f = vec![
            colour(0.0, 1.0, 0.2, 0.5),
            colour(1.0, 2.0, 0.3, 0.25),
            colour(3.0, 4.0, 0.1, 0.5),
        ];
        let whole = composite(&dvr, &tf, &f);
        let n = merge_adjacent(&mut f);
        assert_eq!(n, 2, "the touching pair merges, the gap stays");
        assert_eq!((f[0].t_in, f[0].t_out), (0.0, 2.0));
        let merged = composite(&dvr, &tf, &f[..n]);
        for k in 0..4 {
            assert!((whole.rgba[k] - merged.rgba[k]).abs() < 1e-15);
        }
        // 0.2 + 0.5·0.3 + 0.125·0.1; α = 1 − 0.5·0.25·0.5.
        assert!((whole.rgba[0] - 0.3625).abs() < 1e-15);
        assert!((whole.rgba[3] - 0.9375).abs() < 1e-15);
    }

    #[test]
    fn an_end_hides_what_is_behind() {
        let tf = tf();
        let dvr = Compositing::Dvr {
            early_termination: 1.0,
        };
        let mut f = vec![
            colour(2.0, 3.0, 0.3, 0.5),
            Fragment {
                t_in: 1.5,
                t_out: 1.5,
                payload: Payload::End {
                    rgba: [0.0, 1.0, 0.0, 1.0],
                },
            },
            colour(0.0, 1.0, 0.2, 0.5),
        ];
        sort(&mut f);
        let p = composite(&dvr, &tf, &f);
        assert_eq!(p.rgba, [0.2, 0.5, 0.0, 1.0]);
        let mut w = Vec::new();
        for x in &f {
            x.to_words(&mut w);
        }
        for (k, x) in f.iter().enumerate() {
            let words: [f64; super::super::fragment::WIRE_WORDS] =
                w[k * 8..k * 8 + 8].try_into().unwrap_or([f64::NAN; 8]);
            // Round trip, bit for bit (a NaN first hit included).
            let back = Fragment::from_words(&words).map(|f| {
                let mut w = Vec::new();
                f.to_words(&mut w);
                w.iter().map(|v| v.to_bits()).collect::<Vec<u64>>()
            });
            assert_eq!(back, Some(words.iter().map(|v| v.to_bits()).collect()));
            assert_eq!(Fragment::from_words(&words).map(|f| f.t_in), Some(x.t_in));
        }
    }
}
