//! In-process: the testing support builds a component through the exported table and the ABI
//! adapters, and it behaves as the component itself does.
//!
//! A test binary of its own: it exports a plugin root module, so it must not link another
//! plugin crate (the virtual cell, through the test helpers) that exports one too.

use robcal_sdk::{Error, Measurement, MeasurementDevice, Result, testing::InProcess};

struct Counter(f64);
impl MeasurementDevice for Counter {
    fn measure(&mut self) -> Result<Measurement> {
        self.0 += 1.0;
        Ok(Measurement {
            position: [self.0, 2.0 * self.0, 0.0].into(),
            orientation: None,
            uncertainty: 0.1,
            orientation_sigma: None,
        })
    }
}

robcal_sdk::export_plugin! {
    device "counter": "Counts up" => |s: &str| s.trim().parse::<f64>()
        .map(Counter)
        .map_err(|e| Error::Config(format!("start value: {e}"))),
}

#[test]
fn an_adapter_round_trip_behaves_like_the_component() {
    let plugin = InProcess::<RobcalPlugin>::new().unwrap();
    let mut through_abi = plugin
        .create::<dyn MeasurementDevice>("counter", "10")
        .unwrap();
    let mut direct = Counter(10.0);
    for _ in 0..3 {
        assert_eq!(through_abi.measure().unwrap(), direct.measure().unwrap());
    }
    assert_eq!(plugin.manifest().library, "robcal-tests");
    let err = match plugin.create::<dyn MeasurementDevice>("counter", "ten") {
        Ok(_) => panic!("`ten` is not a number"),
        Err(e) => e,
    };
    assert_eq!(
        err,
        Error::Config("start value: invalid float literal".into())
    );
}
