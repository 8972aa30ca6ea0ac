//! The free-running pacer woken by each sample (`loop.wake = "sample"`,
//! `dcmwalk::bin_support::pacer`): with several samples pending it hands over the newest (the
//! lockstep pacer the oldest: both wait with the same bounded `wait_sensor`), and none within
//! the sample timeout is the plant missing. Real iceoryx2 ports in one process, no timing
//! asserted.
use dcmwalk::bin_support::pacer::{Exit, Next, Pacer};
use dcmwalk_ipc::lockstep::{open_node, ControllerPort, LockstepConfig, Outbox};
use dcmwalk_ipc::{SensorBlock, ServiceNames};
use std::sync::atomic::AtomicU64;
use std::time::Duration;

fn sample(seq: u64) -> SensorBlock {
    SensorBlock {
        seq,
        ..SensorBlock::default()
    }
}

/// The seq of the pacer's next sample, or its exit.
fn next(p: &mut Pacer, port: &ControllerPort) -> Result<u64, Exit> {
    let mut s = SensorBlock::default();
    match p.next(port, &mut s, &AtomicU64::new(0)) {
        Next::Sample { .. } => Ok(s.seq),
        Next::Idle => panic!("a sample-woken pacer never idles"),
        Next::Exit(e) => Err(e),
    }
}

#[test]
fn the_sample_woken_pacer_takes_the_newest_pending_sample() {
    let inst = format!("pacer-wake-{}", std::process::id());
    let cfg = LockstepConfig {
        instance: inst.clone(),
        ..LockstepConfig::default()
    };
    let port = ControllerPort::open(&cfg).expect("controller port");
    let names = ServiceNames::new(&inst);
    let node = open_node("pacer-wake-plant").expect("plant node");
    let plant = Outbox::<SensorBlock>::open(&node, &names.sensor, &names.sensor_event).unwrap();
    let mut on_sample = Pacer::on_sample(Duration::from_secs(20));
    let mut lockstep = Pacer::lockstep(Duration::from_secs(20));
    for seq in 1..=3 {
        plant.send(&sample(seq), true).unwrap();
    }
    assert_eq!(
        next(&mut on_sample, &port),
        Ok(3),
        "the newest of three pending"
    );
    for seq in 4..=5 {
        plant.send(&sample(seq), true).unwrap();
    }
    assert_eq!(next(&mut lockstep, &port), Ok(4), "lockstep: the oldest");
    assert_eq!(next(&mut lockstep, &port), Ok(5));
    let mut short = Pacer::on_sample(Duration::from_millis(20));
    assert_eq!(next(&mut short, &port), Err(Exit::PlantMissing));
}
