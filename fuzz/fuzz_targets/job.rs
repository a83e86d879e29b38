//! Admission of arbitrary text: `job::admit` must return (a plan or an error
//! naming a field), never panic, whatever the bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use msm::job::{self, Limits};

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Err(e) = job::admit(text, &Limits::default()) {
            // every refusal of a job names what it refuses
            assert!(e.field().is_some(), "{e:?}");
        }
    }
});
