#![no_main]
//! `merge`'s reading of a shard record: any JSON, checked field by field.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(v) = serde_json::from_slice::<serde_json::Value>(data) {
        if let Ok(r) = tubemorph::sequence::merge::ShardRecord::from_json(&v) {
            // What merge relies on: a valid shard; it writes back what it read.
            assert!(r.shard.index >= 1 && r.shard.index <= r.shard.count);
            let again = tubemorph::sequence::merge::ShardRecord::from_json(&r.to_json());
            assert!(again.is_ok());
        }
    }
});
