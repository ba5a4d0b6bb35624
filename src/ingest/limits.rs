//! Per-frame limits that need no decoding: the sequence number's range and the drone's boxes.

use crate::proto;

/// The largest seq a frame may carry: the store keeps seqs as signed 64-bit integers, and a
/// larger one would fail the whole batch it lands in instead of this frame alone.
pub const MAX_SEQ: u64 = i64::MAX as u64;

/// Refuses a seq outside `1..=MAX_SEQ`.
pub fn check_seq(seq: u64) -> Result<(), String> {
    if seq == 0 {
        return Err("seq 0 is invalid: sequence numbers start at 1".into());
    }
    if seq > MAX_SEQ {
        return Err(format!("seq {seq} is over the largest seq {MAX_SEQ}"));
    }
    Ok(())
}

/// Refuses more than `max` drone boxes, or a box with a non-finite value.
pub fn check_boxes(boxes: &[proto::BoxDetection], max: usize) -> Result<(), String> {
    if boxes.len() > max {
        return Err(format!(
            "frame has {} drone boxes, over the limit of {max}",
            boxes.len()
        ));
    }
    for (i, b) in boxes.iter().enumerate() {
        let values = [b.left, b.top, b.width, b.height, b.confidence];
        if !values.iter().all(|v| v.is_finite()) {
            return Err(format!(
                "drone box {i} is not finite (left {}, top {}, width {}, height {}, confidence {})",
                b.left, b.top, b.width, b.height, b.confidence
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn boxed(n: usize) -> Vec<proto::BoxDetection> {
        let b = proto::BoxDetection {
            left: 1.0,
            top: 2.0,
            width: 10.0,
            height: 20.0,
            confidence: 0.9,
        };
        vec![b; n]
    }

    #[test]
    fn seq_must_fit_the_store() {
        assert!(check_seq(0).unwrap_err().contains("seq 0"));
        assert!(check_seq(1).is_ok());
        assert!(check_seq(MAX_SEQ).is_ok());
        let r = check_seq((1u64 << 63) + 5).unwrap_err();
        assert!(
            r.contains("9223372036854775813 is over the largest seq"),
            "{r}"
        );
    }

    #[test]
    fn boxes_are_counted_and_must_be_finite() {
        assert!(check_boxes(&boxed(1000), 1000).is_ok());
        let r = check_boxes(&boxed(1001), 1000).unwrap_err();
        assert!(
            r.contains("1001 drone boxes, over the limit of 1000"),
            "{r}"
        );
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let mut b = boxed(3);
            b[2].width = bad;
            let r = check_boxes(&b, 1000).unwrap_err();
            assert!(r.contains("drone box 2 is not finite"), "{r}");
            let mut b = boxed(1);
            b[0].confidence = bad;
            assert!(check_boxes(&b, 1000).is_err());
        }
    }
}
