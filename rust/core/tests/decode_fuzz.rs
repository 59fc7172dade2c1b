//! Decoding fuzz (issue 12): any bytes either decode to a code whose own binary form
//! is exactly those bytes, or give a typed error; nothing panics or allocates from a
//! declared size. Runs for a bounded number of cases, as part of `cargo test`.

use hct_core::*;
use proptest::prelude::*;

fn valid_code() -> impl Strategy<Value = Code> {
    let layer = prop::collection::vec(any::<bool>(), 0..200).prop_map(|v| Layer::from_bools(&v));
    prop::collection::vec(layer, 0..5).prop_map(|l| Code::new(l).unwrap())
}

#[derive(Debug, Clone)]
enum Edit {
    Flip(usize, u8),
    Insert(usize, u8),
    Remove(usize),
    Truncate(usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Flip(i, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Insert(i, b)),
        any::<usize>().prop_map(Edit::Remove),
        any::<usize>().prop_map(Edit::Truncate),
    ]
}

fn apply(mut data: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let n = data.len();
        match *e {
            Edit::Flip(i, b) if n > 0 => data[i % n] ^= b,
            Edit::Insert(i, b) => data.insert(i % (n + 1), b),
            Edit::Remove(i) if n > 0 => {
                data.remove(i % n);
            }
            Edit::Truncate(i) => data.truncate(i % (n + 1)),
            _ => {}
        }
    }
    data
}

fn check(data: &[u8]) -> std::result::Result<(), TestCaseError> {
    match Code::from_bytes(data) {
        Ok(c) => {
            prop_assert_eq!(c.to_bytes(), data.to_vec(), "decoding is not canonical");
            prop_assert!(c.layers().iter().all(|l| l.len() <= hull::code::MAX_LAYER_BITS));
        }
        Err(HctError::Decode(_)) => {}
        Err(e) => prop_assert!(false, "not a decode error: {e:?}"),
    }
    if let Ok((c, used)) = Code::decode_prefix(data) {
        prop_assert_eq!(c.to_bytes(), data[..used].to_vec());
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn mutated_codes_decode_canonically_or_fail_cleanly(c in valid_code(), edits in prop::collection::vec(edit(), 1..4)) {
        let data = c.to_bytes();
        prop_assert_eq!(Code::from_bytes(&data).unwrap(), c);
        check(&apply(data, &edits))?;
    }

    #[test]
    fn random_bytes_after_the_header_fail_cleanly(tail in prop::collection::vec(any::<u8>(), 0..64)) {
        let mut data = vec![b'H', 1];
        data.extend(tail);
        check(&data)?;
    }
}
