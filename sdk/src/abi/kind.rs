//! The component kinds, each named once: the [`Kind`] trait that ties a kind's plain trait
//! object to its `#[sabi_trait]` object, the FFI-safe [`FfiComponent`] and
//! [`FfiComponentKind`], and the plain, type-erased [`Component`]. Everything that is written
//! per kind is generated from the one table at the end of this file.

use std::any::Any;

use abi_stable::{StableAbi, sabi_trait::TD_Opaque, std_types::RBox};

use super::adapters::{Exported, Imported};
use super::traits::{
    FfiCompensator_TO, FfiMeasurementDevice_TO, FfiProgramFormat_TO, FfiRobotController_TO,
    FfiRobotModel_TO, FfiSimulator_TO, FfiSolver_TO,
};
use crate::{
    Compensator, ComponentKind, Error, MeasurementDevice, ProgramFormat, Result, RobotController,
    RobotModel, Simulator, Solver,
};

/// A component kind, implemented on its plain trait object (`dyn RobotController`, …): its
/// [`ComponentKind`] and how the object crosses the ABI. Generic code builds any kind with it:
/// `create::<dyn RobotController>(name, settings)` returns a `Box<dyn RobotController>`.
pub trait Kind: Send + 'static {
    /// The kind's name in manifests and job files.
    const KIND: ComponentKind;
    /// Wraps a component for the ABI; `label` names it in panic messages.
    fn export(object: Box<Self>, label: &str) -> FfiComponent;
    /// Unwraps a component received across the ABI into the plain trait; gives the component
    /// back when it is of another kind. `label` names it in error messages.
    fn import(component: FfiComponent, label: &str) -> Result<Box<Self>, FfiComponent>;
}

/// A component of any kind, in plain Rust: the `Box<K>` of the [`Kind`] `K` its kind names.
pub struct Component {
    kind: ComponentKind,
    object: Box<dyn Any + Send>,
}

impl std::fmt::Debug for Component {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Component::{:?}", self.kind)
    }
}

impl Component {
    /// Erases the kind of `object`.
    pub fn new<K: Kind + ?Sized>(object: Box<K>) -> Component {
        Component {
            kind: K::KIND,
            object: Box::new(object),
        }
    }

    /// Its kind.
    pub fn kind(&self) -> ComponentKind {
        self.kind
    }

    /// The component as the plain trait object of `K`; an error naming both kinds when it is
    /// of another kind.
    pub fn into_kind<K: Kind + ?Sized>(self) -> Result<Box<K>> {
        let kind = self.kind;
        self.object
            .downcast::<Box<K>>()
            .map(|object| *object)
            .map_err(|_| Error::Invalid(format!("expected a {}, got a {kind}", K::KIND)))
    }
}

/// Generates, from one row per kind (`Variant: plain trait object => sabi_trait object`):
/// [`FfiComponent`], [`FfiComponentKind`] and its conversions, and the [`Kind`] impls.
macro_rules! component_kinds {
    ($($(#[doc = $doc:literal])* $variant:ident: $object:ty => $ffi:ident;)*) => {
        /// A component of a library, in FFI-safe form: one variant per kind.
        #[repr(u8)]
        #[derive(StableAbi)]
        pub enum FfiComponent {
            $($(#[doc = $doc])* $variant($ffi<'static, RBox<()>>),)*
        }

        /// [`ComponentKind`] in FFI-safe form.
        #[repr(u8)]
        #[derive(StableAbi, Debug, Clone, Copy, PartialEq, Eq)]
        pub enum FfiComponentKind {
            $($(#[doc = $doc])* $variant,)*
        }

        impl From<ComponentKind> for FfiComponentKind {
            fn from(kind: ComponentKind) -> Self {
                match kind {
                    $(ComponentKind::$variant => FfiComponentKind::$variant,)*
                }
            }
        }

        impl From<FfiComponentKind> for ComponentKind {
            fn from(kind: FfiComponentKind) -> Self {
                match kind {
                    $(FfiComponentKind::$variant => ComponentKind::$variant,)*
                }
            }
        }

        impl FfiComponent {
            /// Its kind.
            pub fn kind(&self) -> ComponentKind {
                match self {
                    $(FfiComponent::$variant(_) => ComponentKind::$variant,)*
                }
            }

            /// Unwraps it into the plain trait of its kind, type-erased; `label` names it in
            /// error messages.
            pub fn into_component(self, label: &str) -> Component {
                match self {
                    $(FfiComponent::$variant(obj) => {
                        Component::new::<$object>(Box::new(Imported::new(label, obj)))
                    })*
                }
            }
        }

        $(
            impl Kind for $object {
                const KIND: ComponentKind = ComponentKind::$variant;

                fn export(object: Box<Self>, label: &str) -> FfiComponent {
                    FfiComponent::$variant($ffi::from_value(Exported::new(label, object), TD_Opaque))
                }

                fn import(component: FfiComponent, label: &str) -> Result<Box<Self>, FfiComponent> {
                    match component {
                        FfiComponent::$variant(obj) => Ok(Box::new(Imported::new(label, obj))),
                        other => Err(other),
                    }
                }
            }
        )*
    };
}

// The order is part of the ABI: new kinds go at the end.
component_kinds! {
    /// A robot model.
    RobotModel: dyn RobotModel => FfiRobotModel_TO;
    /// A controller link.
    RobotController: dyn RobotController => FfiRobotController_TO;
    /// A measuring device.
    MeasurementDevice: dyn MeasurementDevice => FfiMeasurementDevice_TO;
    /// A solver.
    Solver: dyn Solver => FfiSolver_TO;
    /// A compensator.
    Compensator: dyn Compensator => FfiCompensator_TO;
    /// A simulator.
    Simulator: dyn Simulator => FfiSimulator_TO;
    /// A robot program format.
    ProgramFormat: dyn ProgramFormat => FfiProgramFormat_TO;
}
