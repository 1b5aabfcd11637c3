//! Bounded fuzzing of the strict decoder of every wire type (proptest, fixed case counts):
//! arbitrary bytes, and valid encodings with bytes flipped, cut or appended, never panic,
//! and every rejection is a `DecodeError` naming the type asked for; what is accepted passes
//! the type's own checks and encodes back to a message that decodes to itself.
use msgs::*;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// Decodes `bytes` as `M` and checks what the decoder answered.
fn check<M: Message + PartialEq>(bytes: &[u8]) -> Result<(), TestCaseError> {
    match decode::<M>(bytes) {
        Ok(m) => {
            prop_assert!(m.validate().is_ok());
            let again = encode(&m).expect("an accepted message encodes");
            prop_assert_eq!(decode::<M>(&again).expect("re-encoded decodes"), m);
        }
        Err(DecodeError::Malformed { type_name, .. })
        | Err(DecodeError::Trailing { type_name, .. })
        | Err(DecodeError::Field { type_name, .. }) => prop_assert_eq!(type_name, M::TYPE_NAME),
    }
    Ok(())
}

/// Runs [`check`] for every wire type a topic carries.
fn every_type(bytes: &[u8]) -> Result<(), TestCaseError> {
    check::<SensorSample>(bytes)?;
    check::<TileReport>(bytes)?;
    check::<MotorCommand>(bytes)?;
    check::<MotorState>(bytes)?;
    check::<TrialEvent>(bytes)?;
    check::<LearnerStats>(bytes)?;
    check::<PeerStatus>(bytes)?;
    check::<ClockTick>(bytes)?;
    check::<LockstepAck>(bytes)?;
    check::<RobotPose>(bytes)?;
    check::<WorldState>(bytes)?;
    Ok(())
}

/// Valid encodings of each type to mutate (default values and a busy one).
fn seeds() -> Vec<Vec<u8>> {
    let h = Header::new(1 << 40, 123_456_789_012);
    vec![
        encode(&SensorSample { header: h, ldr_ohm: [1e3, 2e4, 3e5], ir: [1, 0, 1], bumper: [0, 1], _pad: [0; 3] })
            .unwrap(),
        encode(&TileReport { header: h, tile: 2, stale: 0b011, _pad: [0; 2], current_a: [0.1, 0.2, 0.3] }).unwrap(),
        encode(&MotorCommand::new(h, Action::Left, 0.1, 0.3)).unwrap(),
        encode(&MotorState::default()).unwrap(),
        encode(&TrialEvent { header: h, trial: 7, kind: 2, ..Default::default() }).unwrap(),
        encode(&LearnerStats::default()).unwrap(),
        encode(&PeerStatus { header: h, participant: 3, alive: 1, _pad: [0; 3] }).unwrap(),
        encode(&ClockTick { header: h, tick: u64::MAX, skips: 3 }).unwrap(),
        encode(&LockstepAck { header: h, participant: 1, _pad: 0, tick: 9, covers: 10 }).unwrap(),
        encode(&RobotPose { header: h, x_m: 1.0, y_m: 2.0, heading_rad: 3.0, _pad: 0 }).unwrap(),
        encode(&WorldState::default()).unwrap(),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10_000, failure_persistence: None, rng_seed: RngSeed::Fixed(13), ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..96)) {
        every_type(&bytes)?;
    }

    #[test]
    fn mutated_encodings(which in 0usize..11, flips in proptest::collection::vec((any::<usize>(), 1u8..=255), 1..4),
                         cut in any::<Option<usize>>(), tail in proptest::collection::vec(any::<u8>(), 0..3)) {
        let mut b = seeds()[which].clone();
        for (at, x) in flips {
            let i = at % b.len();
            b[i] ^= x;
        }
        if let Some(c) = cut {
            b.truncate(c % (b.len() + 1));
        }
        b.extend_from_slice(&tail);
        every_type(&b)?;
    }
}
