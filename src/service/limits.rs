//! What OpenSession accepts: a drone id of a safe shape and a camera in a physical range.
//! Everything beyond them is refused with the reason (gRPC INVALID_ARGUMENT), before any
//! stage sees values its algorithms were never meant for.

use crate::{Error, Result};
use gs_core::Intrinsics;

/// Longest drone id, characters.
pub const MAX_DRONE_ID_CHARS: usize = 128;
/// Largest focal length per pixel of the image's longer side: 100 is a field of view of
/// about half a degree, far narrower than any drone camera.
pub const MAX_FOCAL_PER_PIXEL: f64 = 100.0;
/// How far outside the image the principal point may lie, in image sizes (a strongly
/// off-centre crop still has it within one image size of the frame).
pub const MAX_PRINCIPAL_OFFSET_IMAGES: f64 = 1.0;
/// Largest magnitude of a distortion coefficient: real lenses stay within single digits;
/// beyond this the undistortion's fixed-point iteration diverges.
pub const MAX_DISTORTION: f64 = 100.0;

/// A drone id is 1 to 128 characters of `[A-Za-z0-9._:-]`: safe in logs, paths and URLs.
pub fn check_drone_id(id: &str) -> Result<()> {
    let n = id.chars().count();
    if n == 0 || n > MAX_DRONE_ID_CHARS {
        return Err(Error::InvalidArgument(format!(
            "drone_id must be 1 to {MAX_DRONE_ID_CHARS} characters, got {n}"
        )));
    }
    let ok = |c: char| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | ':' | '-');
    if let Some(c) = id.chars().find(|&c| !ok(c)) {
        return Err(Error::InvalidArgument(format!(
            "drone_id may only hold A-Z, a-z, 0-9, '.', '_', ':' and '-', got {c:?}"
        )));
    }
    Ok(())
}

/// A camera the algorithms can work with: finite, non-zero size within `max_pixels`, focal
/// lengths in (0, 100 x the longer side], the principal point within one image size of the
/// image, distortion coefficients within +/- 100.
pub fn check_intrinsics(k: &Intrinsics, max_pixels: u64) -> Result<()> {
    k.validate()?;
    let px = u64::from(k.width) * u64::from(k.height);
    if px > max_pixels {
        return Err(Error::InvalidArgument(format!(
            "intrinsics {}x{} have {px} pixels, over the limit of {max_pixels}",
            k.width, k.height
        )));
    }
    let (w, h) = (f64::from(k.width), f64::from(k.height));
    let focal_max = MAX_FOCAL_PER_PIXEL * w.max(h);
    for (name, f) in [("fx", k.fx), ("fy", k.fy)] {
        if f > focal_max {
            return Err(Error::InvalidArgument(format!(
                "{name} {f:?} is over {focal_max:?} ({MAX_FOCAL_PER_PIXEL} x the image's longer side)"
            )));
        }
    }
    for (name, c, side) in [("cx", k.cx, w), ("cy", k.cy, h)] {
        let reach = MAX_PRINCIPAL_OFFSET_IMAGES * side;
        if c < -reach || c > side + reach {
            return Err(Error::InvalidArgument(format!(
                "{name} {c:?} is outside [{:?}, {:?}] (the image +/- one image size)",
                -reach,
                side + reach
            )));
        }
    }
    if let Some(d) = &k.distortion {
        if let Some(v) = d.to_vec().into_iter().find(|v| v.abs() > MAX_DISTORTION) {
            return Err(Error::InvalidArgument(format!(
                "distortion coefficient {v:?} is beyond +/- {MAX_DISTORTION}"
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use gs_core::Distortion;

    fn refused(k: &Intrinsics) -> String {
        match check_intrinsics(k, 3840 * 2160) {
            Err(Error::InvalidArgument(m)) => m,
            other => panic!("expected InvalidArgument, got {other:?}"),
        }
    }

    #[test]
    fn drone_ids_of_the_allowed_shape_pass() {
        for id in ["d", "drone-7", "fleet.A:unit_12", &"x".repeat(128)] {
            assert!(check_drone_id(id).is_ok(), "{id}");
        }
    }

    #[test]
    fn drone_ids_too_long_empty_or_with_other_characters_are_refused() {
        let msg = |id: &str| check_drone_id(id).expect_err(id).to_string();
        assert!(msg("").contains("1 to 128 characters, got 0"));
        assert!(msg(&"x".repeat(129)).contains("got 129"));
        for id in ["a b", "a/b", "d\u{0}", "dröne", "<script>", "a\nb"] {
            assert!(msg(id).contains("may only hold"), "{id}");
        }
    }

    #[test]
    fn an_ordinary_camera_passes() {
        assert!(check_intrinsics(&Intrinsics::kinect(), 3840 * 2160).is_ok());
        let tiny = Intrinsics {
            width: 8,
            height: 4,
            cx: 3.5,
            cy: 1.5,
            ..Intrinsics::kinect()
        };
        assert!(check_intrinsics(&tiny, 3840 * 2160).is_ok());
    }

    #[test]
    fn focal_lengths_outside_the_physical_range_are_refused() {
        let k = Intrinsics::kinect();
        assert!(refused(&Intrinsics {
            fx: 64_001.0,
            ..k.clone()
        })
        .contains("fx 64001"));
        assert!(refused(&Intrinsics {
            fy: 1e300,
            ..k.clone()
        })
        .contains("fy"));
        assert!(refused(&Intrinsics {
            fx: 0.0,
            ..k.clone()
        })
        .contains("positive"));
        assert!(check_intrinsics(&Intrinsics { fx: 64_000.0, ..k }, u64::MAX).is_ok());
    }

    #[test]
    fn a_principal_point_beyond_one_image_size_is_refused() {
        let k = Intrinsics::kinect();
        assert!(refused(&Intrinsics {
            cx: 1e300,
            ..k.clone()
        })
        .contains("cx 1e300"));
        assert!(refused(&Intrinsics {
            cx: -640.5,
            ..k.clone()
        })
        .contains("cx"));
        assert!(refused(&Intrinsics {
            cy: 960.5,
            ..k.clone()
        })
        .contains("cy"));
        let edge = Intrinsics {
            cx: -640.0,
            cy: 960.0,
            ..k
        };
        assert!(check_intrinsics(&edge, u64::MAX).is_ok());
    }

    #[test]
    fn sizes_and_distortion_are_bounded() {
        let k = Intrinsics::kinect();
        assert!(refused(&Intrinsics {
            width: 0,
            ..k.clone()
        })
        .contains("size"));
        let r = check_intrinsics(&k, 640 * 480 - 1).unwrap_err().to_string();
        assert!(r.contains("307200 pixels, over the limit of 307199"), "{r}");
        let d = Distortion {
            k2: -100.5,
            ..Distortion::default()
        };
        let r = refused(&Intrinsics {
            distortion: Some(d),
            ..k.clone()
        });
        assert!(r.contains("-100.5 is beyond +/- 100"), "{r}");
        let d = Distortion {
            k1: 100.0,
            ..Distortion::default()
        };
        assert!(check_intrinsics(
            &Intrinsics {
                distortion: Some(d),
                ..k
            },
            u64::MAX
        )
        .is_ok());
    }
}
