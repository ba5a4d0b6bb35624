use super::*;
use crate::ingest::synth;

fn spec(w: u32, h: u32, store: bool) -> FrameSpec {
    FrameSpec {
        intrinsics: Intrinsics {
            width: w,
            height: h,
            ..Intrinsics::kinect()
        },
        depth_scale: 5000.0,
        store_frames: store,
    }
}

fn both(f: &proto::Frame, s: &FrameSpec, lim: &IngestConfig) -> Result<Decoded, String> {
    check_frame(f, s, lim)?;
    decode_frame(f, s, lim)
}

#[test]
fn jpeg_and_16bit_png_decode_to_the_pixels_sent() {
    let f = synth::rgbd_frame("s", 3, 64, 48);
    let d = both(&f, &spec(64, 48, true), &IngestConfig::default()).expect("valid");
    assert_eq!((d.frame.color.width, d.frame.color.height), (64, 48));
    let depth = d.frame.depth.expect("depth");
    // PNG is lossless: the values are exactly the ones encoded.
    assert_eq!(depth.data, synth::depth_u16(64, 48, 3));
    assert_eq!(depth.scale, 5000.0);
    assert_eq!(d.color_blob.expect("blob").mime, "image/jpeg");
    assert_eq!(
        d.depth_blob.expect("blob").data,
        f.depth.expect("depth").data
    );
}

#[test]
fn raw_encodings_decode_and_are_stored_as_png() {
    let rgb = synth::color_rgb(8, 4, 0);
    let depth: Vec<u16> = (0..32).map(|i| i * 100).collect();
    let f = proto::Frame {
        seq: 1,
        color: Some(proto::Image {
            encoding: Encoding::RawRgb8 as i32,
            width: 8,
            height: 4,
            data: rgb.as_raw().clone(),
        }),
        depth: Some(proto::Image {
            encoding: Encoding::RawU16 as i32,
            width: 8,
            height: 4,
            data: depth.iter().flat_map(|v| v.to_le_bytes()).collect(),
        }),
        ..Default::default()
    };
    let d = both(&f, &spec(8, 4, true), &IngestConfig::default()).expect("valid");
    assert_eq!(&d.frame.color.data, rgb.as_raw());
    assert_eq!(d.frame.depth.as_ref().expect("depth").data, depth);
    let png = d.depth_blob.expect("blob");
    let back = image::load_from_memory(&png.data)
        .expect("png")
        .into_luma16();
    assert_eq!(back.into_raw(), depth);
}

fn reject(f: &proto::Frame, s: &FrameSpec, lim: &IngestConfig) -> String {
    both(f, s, lim).expect_err("must be rejected")
}

#[test]
fn every_bad_frame_is_refused_with_a_reason_naming_the_problem() {
    let lim = IngestConfig::default();
    let s = spec(64, 48, false);
    let good = synth::rgbd_frame("s", 1, 64, 48);

    let mut f = good.clone();
    f.seq = 0;
    assert!(reject(&f, &s, &lim).contains("seq 0"));

    let mut f = good.clone();
    f.color.as_mut().expect("c").data = b"not a jpeg at all".to_vec();
    assert!(reject(&f, &s, &lim).contains("undecodable colour JPEG"));

    let mut f = good.clone();
    f.depth.as_mut().expect("d").data.truncate(20);
    assert!(reject(&f, &s, &lim).contains("undecodable depth PNG"));

    let mut f = good.clone();
    f.color.as_mut().expect("c").data.clear();
    assert!(reject(&f, &s, &lim).contains("colour image has empty data"));

    // Size mismatch, declared and (with 0x0 declared) decoded.
    let r = reject(&good, &spec(640, 480, false), &lim);
    assert!(
        r.contains("colour size 64x48 does not match the session intrinsics 640x480"),
        "{r}"
    );
    let mut f = good.clone();
    let c = f.color.as_mut().expect("c");
    (c.width, c.height) = (0, 0);
    let r = reject(&f, &spec(640, 480, false), &lim);
    assert!(r.contains("does not match the session intrinsics"), "{r}");

    // Depth in a colour encoding, and an 8-bit PNG as depth.
    let mut f = good.clone();
    f.depth.as_mut().expect("d").encoding = Encoding::Jpeg as i32;
    assert!(reject(&f, &s, &lim).contains("wrong encoding for depth"));
    let mut f = good.clone();
    let gray8 = image::GrayImage::from_pixel(64, 48, image::Luma([7]));
    f.depth.as_mut().expect("d").data = encode_png(DynamicImage::ImageLuma8(gray8)).expect("png");
    assert!(reject(&f, &s, &lim).contains("depth needs 16-bit"));

    // Limits.
    let small = IngestConfig {
        max_pixels: 1000,
        ..IngestConfig::default()
    };
    assert!(reject(&good, &s, &small).contains("over the limit of 1000"));
    let tiny = IngestConfig {
        max_frame_bytes: 100,
        ..IngestConfig::default()
    };
    assert!(reject(&good, &s, &tiny).contains("bytes, over the limit of 100 bytes"));

    // Raw with the wrong length.
    let mut f = good.clone();
    let c = f.color.as_mut().expect("c");
    c.encoding = Encoding::RawRgb8 as i32;
    c.data = vec![0; 10];
    assert!(reject(&f, &s, &lim).contains("needs 9216 bytes, got 10"));

    let mut f = good;
    f.color = None;
    assert!(reject(&f, &s, &lim).contains("no colour image"));
}

#[test]
fn header_size_is_checked_before_decoding() {
    // 0x0 declared: only the header tells the size; it must still meet the pixel limit.
    let mut f = synth::rgbd_frame("s", 1, 64, 48);
    for img in [f.color.as_mut(), f.depth.as_mut()].into_iter().flatten() {
        (img.width, img.height) = (0, 0);
    }
    let lim = IngestConfig {
        max_pixels: 64 * 47,
        ..IngestConfig::default()
    };
    let r = reject(&f, &spec(64, 48, false), &lim);
    assert!(r.contains("colour image 64x48 has 3072 pixels"), "{r}");
}

#[test]
fn session_size_is_checked_from_the_header_before_decoding() {
    // The PNG's header (64x48) is intact, its pixels cut off: a decode would fail as
    // "undecodable"; the size is refused first, from the header alone.
    let f = synth::rgbd_frame("s", 1, 64, 48);
    let mut d = f.depth.expect("depth");
    (d.width, d.height) = (0, 0);
    d.data.truncate(50);
    let r = decode_depth(&d, &spec(640, 480, false), &IngestConfig::default()).unwrap_err();
    assert!(r.contains("depth size 64x48 does not match"), "{r}");
}

#[test]
fn seq_beyond_the_store_and_bad_drone_boxes_are_refused_alone() {
    let lim = IngestConfig {
        max_drone_boxes: 3,
        ..IngestConfig::default()
    };
    let s = spec(64, 48, false);
    let good = synth::rgbd_frame("s", 1, 64, 48);
    let mut f = good.clone();
    f.seq = (1 << 63) + 5;
    assert!(reject(&f, &s, &lim).contains("over the largest seq"));
    let b = proto::BoxDetection {
        left: 1.0,
        top: 1.0,
        width: 5.0,
        height: 9.0,
        confidence: 0.5,
    };
    let mut f = good.clone();
    f.detections = vec![b; 4];
    assert!(reject(&f, &s, &lim).contains("4 drone boxes, over the limit of 3"));
    let mut f = good.clone();
    f.detections = vec![b, proto::BoxDetection { top: f32::NAN, ..b }];
    assert!(reject(&f, &s, &lim).contains("drone box 1 is not finite"));
    // The neighbouring frame with three good boxes goes through.
    let mut f = good;
    f.detections = vec![b; 3];
    assert!(both(&f, &s, &lim).is_ok());
}
