//! Fuzzing of every inbound decode path of hopper_node (issue 12, item 6a), with
//! proptest: the bytes a subscriber or service server hands to the CDR decoder (RustDDS's
//! `CDRDeserializerAdapter`, which ros2-client uses for every reader), and what the node
//! then does with a decoded value (JumpRequest::new for a JumpCommand, the
//! rcl_interfaces handlers for the parameter services, the volume check of
//! ~/optimize_precharge).
//!
//! Inputs: arbitrary bytes, and structurally valid messages with hostile values (string
//! and sequence lengths up to u32::MAX, NaN and infinities, every enum value). Checked:
//! nothing panics, a decode never makes an allocation anywhere near a claimed length
//! (a counting global allocator), and the node's answer to a decoded hostile request
//! is a refusal with a reason where the value is out of range.
#![cfg(feature = "ros")]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use hopper_actuator::interfaces::messages::{JumpCommand, OptimizePrechargeRequest};
use hopper_actuator::node::parameters::{
    declared_names, describe_parameters, get_parameter_types, get_parameters, list_parameters,
    set_parameters, set_parameters_atomically,
};
use hopper_actuator::node::rcl_interfaces::*;
use hopper_actuator::params::table::Settings;
use hopper_actuator::scenario::actuator::{JumpRequest, MAX_HOPS};
use proptest::prelude::*;
use rustdds::no_key::{DeserializerAdapter, SerializerAdapter};
use rustdds::{CDRDeserializerAdapter, CDRSerializerAdapter, RepresentationIdentifier};
use serde::de::DeserializeOwned;
use serde::Serialize;

// ---- the largest single allocation on this thread, around a decode

struct Counting;

thread_local! {
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = LARGEST.try_with(|m| m.set(m.get().max(layout.size())));
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = LARGEST.try_with(|m| m.set(m.get().max(new_size)));
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// serde's `size_hint::cautious` preallocates at most 1 MiB for a claimed sequence
/// length; everything else grows with the bytes actually there (inputs here are < 64 KiB).
const MAX_ALLOCATION: usize = 1 << 21;

/// Decodes `bytes` as `T` the way a reader does (little- and big-endian CDR); returns
/// the values that decoded. Fails the property on an allocation above MAX_ALLOCATION.
fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<Vec<T>, TestCaseError> {
    let mut out = Vec::new();
    for rep in [
        RepresentationIdentifier::CDR_LE,
        RepresentationIdentifier::CDR_BE,
    ] {
        LARGEST.with(|m| m.set(0));
        let r = CDRDeserializerAdapter::<T>::from_bytes(bytes, rep);
        let largest = LARGEST.with(|m| m.get());
        prop_assert!(
            largest <= MAX_ALLOCATION,
            "decoding {} bytes as {} allocated {largest} bytes at once",
            bytes.len(),
            std::any::type_name::<T>()
        );
        if let Ok(v) = r {
            out.push(v);
        }
    }
    Ok(out)
}

fn encode<T: Serialize>(v: &T) -> Vec<u8> {
    CDRSerializerAdapter::<T>::to_bytes(v).unwrap().to_vec()
}

// ---- what the node does with a decoded value

fn check_command(c: &JumpCommand) -> Result<(), TestCaseError> {
    match JumpRequest::new(c.mode, c.target, c.hops, c.auto_precharge, 1000.0) {
        Ok(r) => {
            prop_assert!(c.mode <= JumpCommand::MODE_TARGET_HEIGHT, "{c:?}");
            prop_assert!(c.target.is_finite() && c.hops <= MAX_HOPS, "{c:?}");
            prop_assert!(r.hops >= 1 && r.hops <= MAX_HOPS);
        }
        Err(reason) => prop_assert!(!reason.is_empty()),
    }
    Ok(())
}

fn check_set(params: &[Parameter]) -> Result<(), TestCaseError> {
    let s = Settings::default();
    let out = set_parameters(&s, params);
    prop_assert_eq!(out.results.len(), params.len());
    for r in &out.results {
        prop_assert!(r.successful || !r.reason.is_empty());
    }
    // A non-finite double is never stored.
    for p in params {
        if p.value.r#type == ParameterType::PARAMETER_DOUBLE && !p.value.double_value.is_finite() {
            prop_assert!(!out.changed.iter().any(|c| c.name == p.name
                && c.value.double_value.to_bits() == p.value.double_value.to_bits()));
        }
    }
    match set_parameters_atomically(&s, params) {
        Ok((next, _)) => prop_assert!(out.results.iter().all(|r| r.successful) || next == s),
        Err(reason) => prop_assert!(!reason.is_empty()),
    }
    Ok(())
}

fn check_names(names: &[String]) -> Result<(), TestCaseError> {
    let s = Settings::default();
    prop_assert_eq!(describe_parameters(names).len(), names.len());
    prop_assert_eq!(get_parameters(&s, names).len(), names.len());
    prop_assert_eq!(get_parameter_types(names).len(), names.len());
    Ok(())
}

/// Every inbound type, from the same bytes.
fn all_paths(bytes: &[u8]) -> Result<(), TestCaseError> {
    for c in decode::<JumpCommand>(bytes)? {
        check_command(&c)?;
    }
    for r in decode::<OptimizePrechargeRequest>(bytes)? {
        // What ~/optimize_precharge accepts: 0 (the current volume) or a finite volume
        // in accumulator.volume's range; anything else is refused before optimising.
        let _ = hopper_actuator::node::jumps::optimize_volume(&Settings::default(), r.volume)
            .map(|v| assert!(v.is_finite() && v > 0.0));
    }
    for r in decode::<ListParametersRequest>(bytes)? {
        let l = list_parameters(&r.prefixes, r.depth);
        prop_assert!(l.names.len() <= declared_names().len());
    }
    for r in decode::<DescribeParametersRequest>(bytes)? {
        check_names(&r.names)?;
    }
    for r in decode::<GetParametersRequest>(bytes)? {
        check_names(&r.names)?;
    }
    for r in decode::<GetParameterTypesRequest>(bytes)? {
        check_names(&r.names)?;
    }
    for r in decode::<SetParametersRequest>(bytes)? {
        check_set(&r.parameters)?;
    }
    for r in decode::<SetParametersAtomicallyRequest>(bytes)? {
        check_set(&r.parameters)?;
    }
    Ok(())
}

// ---- generators

/// A CDR-like stream: lengths and counts (often huge), scalars and bytes, 4-aligned, so
/// the decoder gets past the first field into the nested ones.
fn cdr_stream() -> impl Strategy<Value = Vec<u8>> {
    let word = prop_oneof![
        Just(u32::MAX),
        Just(0x8000_0000u32),
        Just(0x7fff_ffffu32),
        Just(1u32 << 30),
        Just(0u32),
        0u32..16,
        any::<u32>(),
    ];
    let chunk = prop_oneof![
        word.prop_map(|w| w.to_le_bytes().to_vec()),
        Just(f64::NAN.to_le_bytes().to_vec()),
        Just(f64::INFINITY.to_le_bytes().to_vec()),
        Just(b"accumulator.volume\0\0".to_vec()),
        proptest::collection::vec(any::<u8>(), 0..12),
    ];
    proptest::collection::vec(chunk, 0..40).prop_map(|c| c.concat())
}

fn hostile_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(-0.0),
        Just(f64::MAX),
        Just(f64::MIN_POSITIVE),
        any::<f64>(),
    ]
}

fn parameter() -> impl Strategy<Value = Parameter> {
    let names = declared_names();
    let name = prop_oneof![
        proptest::sample::select(names).prop_map(str::to_string),
        ".{0,40}",
    ];
    (
        name,
        any::<u8>(),
        hostile_f64(),
        any::<i64>(),
        any::<bool>(),
        ".{0,20}",
    )
        .prop_map(|(name, ty, d, i, b, s)| {
            let string_value = scratch_path(&name, s);
            Parameter {
                name,
                value: ParameterValue {
                    r#type: ty % 12,
                    bool_value: b,
                    integer_value: i,
                    double_value: d,
                    string_value,
                    ..Default::default()
                },
            }
        })
}

/// An accepted `record.path` is created (the set checks that a bag can go there): a fuzzed
/// path goes under a scratch directory, not into the directory the tests run in. Its odd
/// characters stay; `/` and `..` cannot climb out.
fn scratch_path(name: &str, s: String) -> String {
    if name != "record.path" || s.is_empty() {
        return s;
    }
    let dir = std::env::temp_dir().join(format!("hopper_fuzz_paths_{}", std::process::id()));
    dir.join(s.replace(['/', '.'], "_"))
        .to_string_lossy()
        .into_owned()
}

/// The largest allocation while decoding `bytes` as `T` (little-endian CDR).
fn largest_allocation<T: DeserializeOwned>(bytes: &[u8]) -> (usize, bool) {
    LARGEST.with(|m| m.set(0));
    let ok =
        CDRDeserializerAdapter::<T>::from_bytes(bytes, RepresentationIdentifier::CDR_LE).is_ok();
    (LARGEST.with(|m| m.get()), ok)
}

#[test]
fn the_allocation_counter_sees_a_real_allocation() {
    // A 100 kB frame_id really is allocated: the counter works.
    let mut c = JumpCommand::default();
    c.header.frame_id = "x".repeat(100_000);
    let (largest, ok) = largest_allocation::<JumpCommand>(&encode(&c));
    assert!(ok && largest >= 100_000, "{largest}");
}

#[test]
fn a_claimed_four_giga_element_sequence_allocates_at_most_a_mebibyte() {
    // GetParameters with names.len() = u32::MAX and one real name behind it.
    let mut bytes = u32::MAX.to_le_bytes().to_vec();
    bytes.extend_from_slice(&4u32.to_le_bytes());
    bytes.extend_from_slice(b"abc\0");
    let (largest, ok) = largest_allocation::<GetParametersRequest>(&bytes);
    eprintln!("names.len() = u32::MAX: largest allocation {largest} bytes");
    assert!(!ok);
    // serde's cautious preallocation caps it at 1 MiB, not 4 G x 24 bytes.
    assert!(largest <= 1 << 20, "{largest}");
    // A claimed 4 GB string: nothing near that.
    let mut c = encode(&JumpCommand::default());
    c[8..12].copy_from_slice(&u32::MAX.to_le_bytes()); // frame_id's length
    let (largest, ok) = largest_allocation::<JumpCommand>(&c);
    assert!(!ok && largest < 4096, "{largest}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..4096)) {
        all_paths(&bytes)?;
    }

    #[test]
    fn cdr_shaped_bytes_with_huge_lengths(bytes in cdr_stream()) {
        all_paths(&bytes)?;
    }

    #[test]
    fn a_valid_message_with_one_length_made_huge(
        names in proptest::collection::vec(".{0,30}", 0..8),
        at in any::<prop::sample::Index>(),
        huge in prop_oneof![Just(u32::MAX), Just(0x4000_0000u32), 1u32 << 20..u32::MAX],
    ) {
        // Every 4-aligned word of a real request, in turn, replaced by a huge length.
        let mut bytes = encode(&GetParametersRequest { names });
        let words = bytes.len() / 4;
        if words > 0 {
            let i = at.index(words) * 4;
            bytes[i..i + 4].copy_from_slice(&huge.to_le_bytes());
        }
        all_paths(&bytes)?;
    }

    #[test]
    fn every_command_value(
        mode in any::<u8>(),
        target in hostile_f64(),
        hops in prop_oneof![Just(0u32), Just(1), Just(MAX_HOPS), Just(MAX_HOPS + 1), Just(u32::MAX), any::<u32>()],
        auto_precharge in any::<bool>(),
        frame_id in ".{0,64}",
    ) {
        let mut c = JumpCommand { mode, target, hops, auto_precharge, ..Default::default() };
        c.header.frame_id = frame_id;
        let decoded = decode::<JumpCommand>(&encode(&c))?;
        prop_assert!(!decoded.is_empty());
        let d = &decoded[0];
        prop_assert_eq!((d.mode, d.hops, d.target.to_bits()), (mode, hops, target.to_bits()));
        check_command(d)?;
        let refused = JumpRequest::new(mode, target, hops, auto_precharge, 1000.0).is_err();
        prop_assert_eq!(refused, mode > 2 || !target.is_finite() || hops > MAX_HOPS
            || (mode != 0 && target <= 0.0));
    }

    #[test]
    fn hostile_parameter_values(params in proptest::collection::vec(parameter(), 0..6)) {
        let req = SetParametersRequest { parameters: params };
        for r in decode::<SetParametersRequest>(&encode(&req))? {
            check_set(&r.parameters)?;
        }
        check_set(&req.parameters)?;
    }

    #[test]
    fn hostile_optimize_volume(volume in hostile_f64(), apply in any::<bool>()) {
        let req = OptimizePrechargeRequest { volume, apply };
        let d = &decode::<OptimizePrechargeRequest>(&encode(&req))?[0];
        let s = Settings::default();
        match hopper_actuator::node::jumps::optimize_volume(&s, d.volume) {
            Ok(v) => prop_assert!(v.is_finite() && v > 0.0 && (volume == 0.0 || v == volume)),
            Err(reason) => {
                prop_assert!(!volume.is_finite() || volume != 0.0);
                prop_assert!(reason.contains("out of range"), "{}", reason);
            }
        }
    }
}
