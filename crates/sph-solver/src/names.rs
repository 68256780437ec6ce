//! Method names as serde spells them.
//!
//! Every method choice of the solver ([`DensityKernel`](crate::DensityKernel),
//! [`Integrator`](crate::Integrator), [`WallModel`](crate::WallModel), …) is
//! an enum deriving `Serialize`/`Deserialize` with `rename_all = "snake_case"`:
//! that derive is the one place its names are spelled. [`variant_names`]
//! reads them back, for help texts and lists of allowed values, and
//! [`variant_name`] gives one value's name, for messages and tables.

use std::fmt;

use serde::de::{self, DeserializeOwned, Deserializer, Visitor};
use serde::ser::{self, Impossible, Serialize, Serializer};

/// The names serde accepts for the enum `T`, in declaration order (for a
/// derived `Deserialize`: the variants' serialized names).
///
/// Asks `T`'s `Deserialize` which variants it would accept and stops there;
/// a type that does not deserialize as an enum gives an empty list.
///
/// ```
/// use sph_solver::{Integrator, variant_names};
/// assert_eq!(
///     variant_names::<Integrator>(),
///     ["symplectic_euler", "velocity_verlet"]
/// );
/// ```
pub fn variant_names<T: DeserializeOwned>() -> &'static [&'static str] {
    let mut names: &'static [&'static str] = &[];
    // The introspecting deserializer always ends in `Stop`.
    let _ = T::deserialize(Introspect { names: &mut names });
    names
}

/// The serde name of an enum value's variant (`"velocity_verlet"`), or
/// `None` if `value` does not serialize as an enum variant.
///
/// ```
/// use sph_solver::{DensityKernel, EquationOfState, variant_name};
/// assert_eq!(variant_name(&DensityKernel::WendlandC2), Some("wendland_c2"));
/// assert_eq!(variant_name(&EquationOfState::Tait { gamma: 7.0 }), Some("tait"));
/// assert_eq!(variant_name(&1.0f32), None);
/// ```
pub fn variant_name<T: Serialize + ?Sized>(value: &T) -> Option<&'static str> {
    match value.serialize(VariantName) {
        Ok(name) | Err(Stop(Some(name))) => Some(name),
        Err(Stop(None)) => None,
    }
}

/// A serializer that returns the variant name and refuses everything else.
struct VariantName;

impl ser::Error for Stop {
    fn custom<T: fmt::Display>(_message: T) -> Self {
        Stop(None)
    }
}

/// Every `serialize_*` method that is not an enum variant: refused.
macro_rules! refuse {
    ($($method:ident($($ty:ty),*)),* $(,)?) => {
        $(fn $method(self, $(_: $ty),*) -> Result<Self::Ok, Stop> { Err(Stop(None)) })*
    };
}

impl Serializer for VariantName {
    type Ok = &'static str;
    type Error = Stop;
    type SerializeSeq = Impossible<&'static str, Stop>;
    type SerializeTuple = Impossible<&'static str, Stop>;
    type SerializeTupleStruct = Impossible<&'static str, Stop>;
    type SerializeTupleVariant = Impossible<&'static str, Stop>;
    type SerializeMap = Impossible<&'static str, Stop>;
    type SerializeStruct = Impossible<&'static str, Stop>;
    type SerializeStructVariant = Impossible<&'static str, Stop>;

    refuse! {
        serialize_bool(bool), serialize_i8(i8), serialize_i16(i16), serialize_i32(i32),
        serialize_i64(i64), serialize_u8(u8), serialize_u16(u16), serialize_u32(u32),
        serialize_u64(u64), serialize_f32(f32), serialize_f64(f64), serialize_char(char),
        serialize_str(&str), serialize_bytes(&[u8]), serialize_none(), serialize_unit(),
        serialize_unit_struct(&'static str),
    }

    fn serialize_some<T: Serialize + ?Sized>(self, _: &T) -> Result<Self::Ok, Stop> {
        Err(Stop(None))
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: &T,
    ) -> Result<Self::Ok, Stop> {
        Err(Stop(None))
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, Stop> {
        Err(Stop(None))
    }
    fn serialize_tuple(self, _: usize) -> Result<Self::SerializeTuple, Stop> {
        Err(Stop(None))
    }
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleStruct, Stop> {
        Err(Stop(None))
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, Stop> {
        Err(Stop(None))
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Self::SerializeStruct, Stop> {
        Err(Stop(None))
    }

    // The variants: their name is all that is wanted.
    fn serialize_unit_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
    ) -> Result<Self::Ok, Stop> {
        Ok(variant)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        _: &T,
    ) -> Result<Self::Ok, Stop> {
        Ok(variant)
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, Stop> {
        // The name is known before the fields; stop with it (`Impossible`
        // has no value, so the name travels in the error).
        Err(Stop(Some(variant)))
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, Stop> {
        Err(Stop(Some(variant)))
    }
}

/// A deserializer that records the variant list it is asked for.
struct Introspect<'a> {
    names: &'a mut &'static [&'static str],
}

/// The only "error" of [`Introspect`] and [`VariantName`]: they never
/// produce a value, except a variant name that travels out in it.
#[derive(Debug)]
struct Stop(Option<&'static str>);

impl fmt::Display for Stop {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("variant names only")
    }
}

impl std::error::Error for Stop {}

impl de::Error for Stop {
    fn custom<T: fmt::Display>(_message: T) -> Self {
        Stop(None)
    }
}

impl<'de> Deserializer<'de> for Introspect<'_> {
    type Error = Stop;

    fn deserialize_any<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, Stop> {
        Err(Stop(None))
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        variants: &'static [&'static str],
        _visitor: V,
    ) -> Result<V::Value, Stop> {
        *self.names = variants;
        Err(Stop(None))
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf option unit unit_struct newtype_struct seq tuple
        tuple_struct map struct identifier ignored_any
    }
}

#[cfg(test)]
mod tests {
    use super::{variant_name, variant_names};
    use crate::{
        DensityKernel, EquationOfState, EquationOfStateKind, FluidScheme, Integrator, Preset,
        PressureForce, PressureKernel, TimeStep, TimeStepLimit, WallModel,
    };
    use serde::Deserialize;
    use serde::de::IntoDeserializer;
    use serde::de::value::{Error, StrDeserializer};

    /// Today's spellings (scene files and tests use them): they must not change.
    #[test]
    fn every_method_keeps_its_spelling() {
        assert_eq!(variant_names::<DensityKernel>(), ["poly6", "wendland_c2"]);
        assert_eq!(variant_names::<PressureKernel>(), ["density", "spiky"]);
        assert_eq!(
            variant_names::<PressureForce>(),
            ["symmetric", "muller2003"]
        );
        assert_eq!(
            variant_names::<Integrator>(),
            ["symplectic_euler", "velocity_verlet"]
        );
        assert_eq!(variant_names::<WallModel>(), ["dummy", "akinci"]);
        assert_eq!(variant_names::<EquationOfStateKind>(), ["linear", "tait"]);
        assert_eq!(variant_names::<EquationOfState>(), ["linear", "tait"]);
        assert_eq!(variant_names::<Preset>(), ["water", "paper"]);
        assert_eq!(variant_names::<FluidScheme>(), ["wcsph", "dfsph"]);
        assert_eq!(variant_names::<TimeStep>(), ["adaptive", "fixed"]);
        assert_eq!(
            variant_names::<TimeStepLimit>(),
            [
                "sound_speed",
                "force",
                "viscosity",
                "maximum",
                "fixed",
                "particle_speed"
            ]
        );
        assert!(variant_names::<f32>().is_empty());
    }

    #[test]
    fn a_name_parses_back_and_an_unknown_one_lists_the_choices() {
        let parse = |name: &str| {
            let d: StrDeserializer<'_, Error> = name.into_deserializer();
            Integrator::deserialize(d)
        };
        assert_eq!(parse("velocity_verlet"), Ok(Integrator::VelocityVerlet));
        let e = parse("euler").expect_err("unknown").to_string();
        assert_eq!(
            e,
            "unknown variant `euler`, expected `symplectic_euler` or `velocity_verlet`"
        );
    }

    #[test]
    fn a_value_names_its_variant() {
        assert_eq!(variant_name(&WallModel::Akinci), Some("akinci"));
        assert_eq!(variant_name(&PressureForce::Muller2003), Some("muller2003"));
        assert_eq!(variant_name(&TimeStep::Fixed(1e-3)), Some("fixed"));
        assert_eq!(variant_name(&TimeStep::adaptive(1e-2)), Some("adaptive"));
        assert_eq!(
            variant_name(&EquationOfState::Tait { gamma: 7.0 }),
            Some("tait")
        );
        assert_eq!(variant_name("tait"), None);
        assert_eq!(variant_name(&Some(Preset::Paper)), None);
    }

    #[test]
    fn time_step_limit_names_are_the_serde_names() {
        for limit in [
            TimeStepLimit::SoundSpeed,
            TimeStepLimit::Force,
            TimeStepLimit::Viscosity,
            TimeStepLimit::Maximum,
            TimeStepLimit::Fixed,
            TimeStepLimit::ParticleSpeed,
        ] {
            let d: StrDeserializer<'_, Error> = limit.name().into_deserializer();
            assert_eq!(TimeStepLimit::deserialize(d), Ok(limit));
        }
    }
}
