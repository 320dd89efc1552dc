//! The `emscon` simulator over a real loopback socket: it measures the cell's true TCP in the
//! tracker frame, and finds the cell by name even when the cell is made after it.

use std::net::TcpStream;
use std::time::{Duration, Instant};

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use robcal_leica_emscon_link::{
    Command, PacketReader, Reply, ResultStatus, TrackerError, write_packet,
};
use robcal_sdk::testing::InProcess;
use robcal_sdk::{RobotController, Simulator};
use robcal_virtual_cell::{CellHandle, RobcalPlugin, VirtualController};

fn simulator(settings: &str) -> robcal_sdk::Result<Box<dyn Simulator>> {
    InProcess::<RobcalPlugin>::new()?.create::<dyn Simulator>("emscon", settings)
}

const EXACT: &str = "[noise]\nangular_um = 0.0\nangular_um_per_m = 0.0\ndistance_um = 0.0\n\
                     distance_um_per_m = 0.0\n";

struct Client {
    tcp: TcpStream,
    reader: PacketReader,
}

impl Client {
    fn connect(endpoint: &str) -> Client {
        Client {
            tcp: TcpStream::connect(endpoint).unwrap(),
            reader: PacketReader::new(),
        }
    }

    fn next(&mut self) -> Reply {
        let deadline = Instant::now() + Duration::from_secs(5);
        let bytes = self.reader.read(&mut self.tcp, deadline).unwrap().unwrap();
        Reply::decode(&bytes).unwrap()
    }

    fn ask(&mut self, c: Command) -> Reply {
        write_packet(&mut self.tcp, &c.encode()).unwrap();
        self.next()
    }

    /// One stationary measurement after a search: the position in the tracker frame (mm).
    fn measure(&mut self) -> [f64; 3] {
        self.ask(Command::FindReflector {
            approx_distance: 2000.0,
        });
        match self.ask(Command::StartMeasurement) {
            Reply::Answer { status, .. } if status == ResultStatus::ALL_OK => {}
            other => panic!("StartMeasurement: {other:?}"),
        }
        match self.next() {
            Reply::SingleMeasResult(m) => m.position,
            other => panic!("expected a 3-DoF result, got {other:?}"),
        }
    }
}

#[test]
fn the_tracker_measures_the_true_tcp_of_a_cell_made_after_it() {
    let station = Isometry3::from_parts(
        Translation3::new(3000.0, 500.0, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 170f64.to_radians()),
    );
    let settings = format!(
        "cell = \"tracker-sim\"\n[station]\nposition_mm = [3000.0, 500.0, 0.0]\n\
         rotation_deg = [0.0, 0.0, 170.0]\n{EXACT}"
    );
    let mut sim = simulator(&settings).unwrap();
    let endpoint = sim.endpoint().unwrap();
    assert!(endpoint.starts_with("127.0.0.1:"), "{endpoint}");
    let mut client = Client::connect(&endpoint);
    client.ask(Command::Initialize);

    let mut controller =
        VirtualController::from_settings("cell = \"tracker-sim\"\nseed = 3\n").unwrap();
    let cell = CellHandle::attach("tracker-sim", "test").unwrap();
    for joints in [
        [0.0, 10.0, 10.0, 0.0, 45.0, 0.0],
        [30.0, 25.0, -5.0, 20.0, 60.0, -40.0],
    ] {
        let q: Vec<f64> = joints.iter().map(|d: &f64| d.to_radians()).collect();
        controller.move_joints(&q).unwrap();
        let truth = cell.with(|c| c.true_tcp()).unwrap();
        let want = (station.inverse() * Point3::from(truth.translation.vector)).coords;
        let got = Vector3::from(client.measure());
        assert!((got - want).norm() < 1e-6, "{got} vs {want}");
    }
    drop(client);
    sim.stop().unwrap();
}

#[test]
fn a_missing_cell_is_refused_and_named_when_the_simulator_stops() {
    let mut sim = simulator(&format!("cell = \"no-such-cell\"\n{EXACT}")).unwrap();
    let mut client = Client::connect(&sim.endpoint().unwrap());
    client.ask(Command::Initialize);
    let reply = client.ask(Command::FindReflector {
        approx_distance: 2000.0,
    });
    let Reply::Answer { status, .. } = reply else {
        panic!("{reply:?}")
    };
    assert!(
        !matches!(status.error(), None | Some(TrackerError::ReflectorLost)),
        "{status:?}"
    );
    drop(client);
    let err = sim.stop().unwrap_err().to_string();
    assert!(err.contains("no-such-cell"), "{err}");
}

#[test]
fn bad_settings_are_named() {
    for (text, needle) in [
        ("cell = 3", "cell = 3"),
        ("station = 1", "station"),
        ("[noise]\nangular = 1.0", "unknown field `angular`"),
    ] {
        let Err(err) = simulator(text) else {
            panic!("{text:?}: accepted")
        };
        let err = err.to_string();
        assert!(err.contains(needle), "{text:?}: {err}");
    }
}
