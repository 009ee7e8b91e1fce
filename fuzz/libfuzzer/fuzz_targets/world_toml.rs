//! libFuzzer over the world file loader: the same entry as `inchworm-fuzz`'s
//! `world_toml` target (parse and check; any panic is a finding).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    inchworm_fuzz::targets::world_toml(data);
});
