//! Command parameters: units, coordinate system, environment, measurement mode, stationary mode.
//!
//! Codes as in Leica's `Enum.h` / `ES_C_API_Def.h` (emScon TPI/SDK 3.6, public copies).

use serde::Deserialize;

use crate::wire::code_enum;

code_enum! {
    /// `ES_LengthUnit`.
    pub enum LengthUnit { Meter = 0, Millimeter = 1, Micron = 2, Foot = 3, Yard = 4, Inch = 5 }
}

code_enum! {
    /// `ES_AngleUnit`.
    pub enum AngleUnit { Radian = 0, Degree = 1, Gon = 2 }
}

code_enum! {
    /// `ES_TemperatureUnit`.
    pub enum TemperatureUnit { Celsius = 0, Fahrenheit = 1 }
}

code_enum! {
    /// `ES_PressureUnit` (hPa equals mbar).
    pub enum PressureUnit { Mbar = 0, HPascal = 1, KPascal = 2, MmHg = 3, Psi = 4, InH2O = 5, InHg = 6 }
}

code_enum! {
    /// `ES_HumidityUnit`: relative humidity (%) only.
    pub enum HumidityUnit { RelativeHumidity = 0 }
}

code_enum! {
    /// `ES_CoordinateSystemType`: right-handed Cartesian (`RHR`), left-handed, cylindrical,
    /// spherical.
    pub enum CoordinateSystem { Rhr = 0, Lhrx = 1, Lhry = 2, Lhrz = 3, Ccw = 4, Ccc = 5, Scw = 6, Scc = 7 }
}

code_enum! {
    /// `ES_MeasMode`. robcal uses the two stationary modes.
    pub enum MeasMode {
        Stationary = 0, ContinuousTime = 1, ContinuousDistance = 2, Grid = 3, SphereCenter = 4,
        CircleCenter = 5, SixDofStationary = 6, SixDofContinuousTime = 7,
        SixDofContinuousDistance = 8, SixDofGrid = 9, SixDofSphereCenter = 10,
        SixDofCircleCenter = 11,
    }
}

/// `SystemUnitsDataT`: the units of every value the tracker sends and takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Units {
    /// Lengths.
    pub length: LengthUnit,
    /// Angles.
    pub angle: AngleUnit,
    /// Temperatures.
    pub temperature: TemperatureUnit,
    /// Pressures.
    pub pressure: PressureUnit,
    /// Humidity.
    pub humidity: HumidityUnit,
}

impl Units {
    /// The units robcal works in: mm, deg, °C, mbar, % RH.
    pub const ROBCAL: Units = Units {
        length: LengthUnit::Millimeter,
        angle: AngleUnit::Degree,
        temperature: TemperatureUnit::Celsius,
        pressure: PressureUnit::Mbar,
        humidity: HumidityUnit::RelativeHumidity,
    };
}

/// `EnvironmentDataT`: the air the tracker computes its refractive index from.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Environment {
    /// Air temperature (°C).
    #[serde(default = "default_temperature")]
    pub temperature_c: f64,
    /// Air pressure (mbar).
    #[serde(default = "default_pressure")]
    pub pressure_mbar: f64,
    /// Relative humidity (%).
    #[serde(default = "default_humidity")]
    pub humidity_percent: f64,
}

fn default_temperature() -> f64 {
    20.0
}
fn default_pressure() -> f64 {
    1013.25
}
fn default_humidity() -> f64 {
    50.0
}

impl Default for Environment {
    fn default() -> Self {
        Environment {
            temperature_c: default_temperature(),
            pressure_mbar: default_pressure(),
            humidity_percent: default_humidity(),
        }
    }
}

impl Environment {
    /// Checks the values against the range of air a tracker works in.
    pub fn validate(&self, table: &str) -> robcal_sdk::Result<()> {
        for (key, v, lo, hi, unit) in [
            ("temperature_c", self.temperature_c, -20.0, 60.0, "°C"),
            ("pressure_mbar", self.pressure_mbar, 500.0, 1200.0, "mbar"),
            ("humidity_percent", self.humidity_percent, 0.0, 100.0, "%"),
        ] {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(robcal_sdk::Error::Config(format!(
                    "{table}.{key}: expected {lo} to {hi} {unit}, got {v}"
                )));
            }
        }
        Ok(())
    }

    /// Group refractive index of the air (NIST shop-floor approximation of the Edlén equation:
    /// n = 1 + 7.86e-4·p/(273 + t) − 1.5e-11·RH·(t² + 160), p in kPa).
    pub fn refractive_index(&self) -> f64 {
        let t = self.temperature_c;
        let p_kpa = self.pressure_mbar / 10.0;
        1.0 + 7.86e-4 * p_kpa / (273.0 + t) - 1.5e-11 * self.humidity_percent * (t * t + 160.0)
    }
}

/// `StationaryModeDataT`: how a stationary measurement averages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StationaryMode {
    /// Averaging time of one stationary measurement (ms, `lMeasTime`).
    #[serde(default = "default_measure_time")]
    pub measure_time_ms: u32,
    /// Measure the distance with the ADM rather than the interferometer (`bUseADM`; Leica notes
    /// it has no effect in 6-DoF mode nor on AT4xx trackers).
    #[serde(default)]
    pub use_adm: bool,
}

fn default_measure_time() -> u32 {
    1000
}

impl Default for StationaryMode {
    fn default() -> Self {
        StationaryMode {
            measure_time_ms: default_measure_time(),
            use_adm: false,
        }
    }
}
