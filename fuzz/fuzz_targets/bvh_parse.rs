//! BVH text → parse → canonical clip: must return errors, never panic, on any input.

#![no_main]

use choreo_core::io::bvh::{self, ImportOptions};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(file) = bvh::parse(text) {
        // Re-serialising values and converting exercise the paths past the parser too.
        assert_eq!(file.motion.len(), file.frame_count * file.channel_count());
        if let Ok((clip, _)) = bvh::import_str(text, "fuzz", "fuzz", &ImportOptions::default()) {
            assert!(clip.validate().is_ok(), "import returned an invalid clip");
        }
    }
});
