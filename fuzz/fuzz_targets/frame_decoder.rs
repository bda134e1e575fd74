//! Feeds arbitrary bytes to the stream reader and the frame decoder: neither may panic,
//! and every frame that decodes must re-encode to a frame that decodes to the same message.
#![no_main]

use awda_schema::limits::{MAX_FRAME_BYTES, MAX_PAYLOAD_BYTES};
use awda_schema::{decode_frame, encode_frame, FrameReader, Push};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut direct = data.to_vec();
    let _ = decode_frame(&mut direct);

    let mut reader = Box::new(FrameReader::<4096>::default());
    for &b in data {
        if let Push::Frame(n) = reader.push(b) {
            if let Ok(msg) = decode_frame(reader.frame(n)) {
                let mut scratch = vec![0u8; MAX_PAYLOAD_BYTES];
                let mut out = vec![0u8; MAX_FRAME_BYTES];
                let len = encode_frame(&msg, &mut scratch, &mut out).expect("a decoded message re-encodes");
                let again = decode_frame(&mut out[..len]).expect("a re-encoded message decodes");
                assert_eq!(format!("{again:?}"), format!("{msg:?}"));
            }
        }
    }
});
