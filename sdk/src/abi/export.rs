//! The plugin side of the ABI: the constructor table that [`crate::export_plugin!`] fills in,
//! and the `extern "C"` entry points generated from it.

use abi_stable::{
    library::{__call_root_module_loader, RootModuleResult},
    prefix_type::PrefixTypeTrait,
    std_types::{RResult, RStr},
};

use super::{
    FfiComponent, FfiComponentInfo, FfiComponentKind, FfiManifest, PluginError, PluginModule,
    PluginModuleRef, guard,
};
use crate::{ComponentKind, Error, Result};

/// One exported constructor.
#[derive(Debug, Clone, Copy)]
pub struct ComponentEntry {
    /// The kind it builds.
    pub kind: ComponentKind,
    /// The component name (as job files name it).
    pub name: &'static str,
    /// One-line description, shown by `robcal plugins`.
    pub description: &'static str,
    /// Builds the component from the text of its TOML settings table and wraps it for the
    /// ABI; `label` names it in panic messages.
    pub build: fn(settings_toml: &str, label: &str) -> Result<FfiComponent>,
}

/// What a library exports: its name, version and constructors.
#[derive(Debug, Clone, Copy)]
pub struct PluginTable {
    /// Library name.
    pub library: &'static str,
    /// Library version (the plugin crate's `CARGO_PKG_VERSION`).
    pub version: &'static str,
    /// The constructors.
    pub components: &'static [ComponentEntry],
}

/// Implemented by the type that [`crate::export_plugin!`] generates (`RobcalPlugin`).
pub trait ExportedPlugin {
    /// The library's table.
    const TABLE: PluginTable;

    /// The root module, built in-process (what the exported symbol hands to the host).
    fn root_module() -> PluginModuleRef {
        PluginModule {
            manifest: manifest_entry::<Self>,
            create: create_entry::<Self>,
        }
        .leak_into_prefix()
    }
}

fn library_label(table: &PluginTable) -> String {
    format!("library {} {}", table.library, table.version)
}

fn ffi<T>(result: Result<T>) -> RResult<T, PluginError> {
    result.map_err(PluginError::from).into()
}

extern "C" fn manifest_entry<P: ExportedPlugin + ?Sized>() -> RResult<FfiManifest, PluginError> {
    let table = P::TABLE;
    ffi(guard(&library_label(&table), "manifest", || {
        Ok(FfiManifest {
            library: table.library.into(),
            version: table.version.into(),
            sdk_version: crate::SDK_VERSION.into(),
            components: table
                .components
                .iter()
                .map(|c| FfiComponentInfo {
                    kind: c.kind.into(),
                    name: c.name.into(),
                    description: c.description.into(),
                })
                .collect(),
        })
    }))
}

extern "C" fn create_entry<P: ExportedPlugin + ?Sized>(
    kind: FfiComponentKind,
    name: RStr<'_>,
    settings_toml: RStr<'_>,
) -> RResult<FfiComponent, PluginError> {
    let table = P::TABLE;
    let kind = ComponentKind::from(kind);
    let name = name.as_str();
    ffi(guard(&library_label(&table), "create", || {
        let entry = table
            .components
            .iter()
            .find(|c| c.kind == kind && c.name == name)
            .ok_or_else(|| {
                let offered: Vec<String> = table
                    .components
                    .iter()
                    .map(|c| format!("{} `{}`", c.kind, c.name))
                    .collect();
                Error::Invalid(format!(
                    "{} has no {kind} named `{name}` (it provides: {})",
                    library_label(&table),
                    if offered.is_empty() {
                        "nothing".to_owned()
                    } else {
                        offered.join(", ")
                    }
                ))
            })?;
        let label = format!("{kind} `{name}` ({} {})", table.library, table.version);
        guard(&label, "create", || {
            (entry.build)(settings_toml.as_str(), &label)
        })
    }))
}

/// The loader behind the exported `LibHeader` symbol.
#[doc(hidden)]
pub extern "C" fn root_module_loader<P: ExportedPlugin>() -> RootModuleResult {
    __call_root_module_loader(P::root_module)
}

/// Exports a plugin library: its name and its component constructors.
///
/// ```text
/// robcal_sdk::export_plugin! {
///     name: "vendor-tracker",   // optional; default: the crate name
///     device "sim-tracker": "Simulated laser tracker with a fixed offset"
///         => SimTracker::from_settings,
///     solver "lm": "Levenberg–Marquardt (Eq. 6)"
///         => |settings: &str| LevenbergMarquardt::from_settings(settings),
/// }
/// ```
///
/// Each line is `KIND "NAME": "DESCRIPTION" => CONSTRUCTOR`, where `KIND` is one of
/// `robot_model`, `controller`, `device`, `solver`, `compensator`, `simulator`,
/// `program_format`, and `CONSTRUCTOR` is any
/// function or non-capturing closure `fn(&str) -> robcal_sdk::Result<T>` taking the TOML text of
/// the component's settings table, with `T` implementing the matching trait. The library
/// version is the crate's `CARGO_PKG_VERSION`.
///
/// The macro defines `pub struct RobcalPlugin` (for in-process tests with
/// [`crate::testing`]) and the exported root-module symbol; use it once per crate, and do not
/// link two plugin crates as rlibs into one binary (the exported symbols would clash).
#[macro_export]
macro_rules! export_plugin {
    (name: $library:expr, $($components:tt)*) => {
        $crate::__export_plugin_table! { $library; $($components)* }
    };
    ($($components:tt)*) => {
        $crate::__export_plugin_table! { env!("CARGO_PKG_NAME"); $($components)* }
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __export_plugin_table {
    ($library:expr; $($kind:ident $name:literal : $description:literal => $build:expr),* $(,)?) => {
        /// This crate's exported plugin library (see `robcal_sdk::testing` for in-process tests).
        #[derive(Debug, Clone, Copy)]
        pub struct RobcalPlugin;

        impl $crate::abi::ExportedPlugin for RobcalPlugin {
            const TABLE: $crate::abi::PluginTable = $crate::abi::PluginTable {
                library: $library,
                version: env!("CARGO_PKG_VERSION"),
                components: &[$($crate::__export_plugin_entry!($kind, $name, $description, $build)),*],
            };
        }

        // The symbol abi_stable's loader looks up (`abi_stable::library::ROOT_MODULE_LOADER_NAME`).
        #[doc(hidden)]
        #[unsafe(no_mangle)]
        #[allow(non_upper_case_globals)]
        pub static _1as_0lib_1header_0root_bmodule_bloader: $crate::abi::__private::LibHeader = unsafe {
            // SAFETY: the constructor returns the root module of type `PluginModuleRef`.
            $crate::abi::__private::LibHeader::from_constructor::<$crate::abi::PluginModuleRef>(
                $crate::abi::__private::root_module_loader::<RobcalPlugin>,
                $crate::abi::__private::CheckTypeLayout::Yes,
            )
        };
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __export_plugin_entry {
    (@entry $object:ty, $name:literal, $description:literal, $build:expr) => {
        $crate::abi::ComponentEntry {
            kind: <$object as $crate::abi::Kind>::KIND,
            name: $name,
            description: $description,
            build: |settings: &str, label: &str| {
                ($build)(settings).map(|c| {
                    <$object as $crate::abi::Kind>::export(::std::boxed::Box::new(c), label)
                })
            },
        }
    };
    (robot_model, $($rest:tt)*) => { $crate::__export_plugin_entry!(@entry dyn $crate::RobotModel, $($rest)*) };
    (controller, $($rest:tt)*) => { $crate::__export_plugin_entry!(@entry dyn $crate::RobotController, $($rest)*) };
    (device, $($rest:tt)*) => { $crate::__export_plugin_entry!(@entry dyn $crate::MeasurementDevice, $($rest)*) };
    (solver, $($rest:tt)*) => { $crate::__export_plugin_entry!(@entry dyn $crate::Solver, $($rest)*) };
    (compensator, $($rest:tt)*) => { $crate::__export_plugin_entry!(@entry dyn $crate::Compensator, $($rest)*) };
    (simulator, $($rest:tt)*) => { $crate::__export_plugin_entry!(@entry dyn $crate::Simulator, $($rest)*) };
    (program_format, $($rest:tt)*) => { $crate::__export_plugin_entry!(@entry dyn $crate::ProgramFormat, $($rest)*) };
    ($other:ident, $($rest:tt)*) => {
        compile_error!(concat!(
            "unknown component kind `", stringify!($other),
            "`; expected robot_model, controller, device, solver, compensator, simulator or \
             program_format"
        ))
    };
}
