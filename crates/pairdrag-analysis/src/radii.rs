//! Particle radii of bidisperse (or polydisperse) suspensions: bond centre distances and
//! sphere volumes. Lengths in d; the monodisperse default is a = 1/2 (d = 1).
//!
//! Functions that take `radii: Option<&[f64]>` read `None` as unit diameters, as
//! [`crate::voronoi::tessellate`] does. The arithmetic is chosen so that radii 1/2 give results
//! bit-identical to the unit-diameter formulas: r = (a_i + a_j) + h = 1 + h exactly, and
//! v = (π/6)(2a)³ = π/6 exactly.

use std::f64::consts::PI;

use pairdrag_core::observe::Bond;

/// Radius of the monodisperse default, d/2.
pub const UNIT_RADIUS: f64 = 0.5;

/// Bad radii, or a bond that names a particle without a radius.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RadiiError {
    #[error("{got} radii for {expected} particles")]
    Length { expected: usize, got: usize },
    #[error("radius {index} = {value} is not finite and positive")]
    BadRadius { index: usize, value: f64 },
    #[error("bond ({i}, {j}) refers to a particle ≥ the {n} that have radii")]
    BondIndex { i: u32, j: u32, n: usize },
}

/// Checks that there are `n` radii, all finite and > 0.
pub fn check_radii(radii: &[f64], n: usize) -> Result<(), RadiiError> {
    if radii.len() != n {
        return Err(RadiiError::Length {
            expected: n,
            got: radii.len(),
        });
    }
    match radii.iter().position(|a| !(a.is_finite() && *a > 0.0)) {
        Some(index) => Err(RadiiError::BadRadius {
            index,
            value: radii[index],
        }),
        None => Ok(()),
    }
}

/// All radii equal (or none): the radical tessellation is then the Voronoi one.
pub fn all_equal(radii: &[f64]) -> bool {
    radii.windows(2).all(|w| w[0] == w[1])
}

/// Volume (4/3)π a³ of a sphere of radius `radius`, computed as (π/6)(2a)³ so that a = 1/2
/// gives exactly π/6.
pub fn sphere_volume(radius: f64) -> f64 {
    let d = 2.0 * radius;
    PI / 6.0 * (d * d * d)
}

/// Centre distance r = a_i + a_j + h of a bond (surface gap h = `bond.gap`); `None` = unit
/// diameters, r = 1 + h.
pub fn centre_distance(b: &Bond, radii: Option<&[f64]>) -> Result<f64, RadiiError> {
    let Some(radii) = radii else {
        return Ok(1.0 + b.gap);
    };
    match (radii.get(b.i as usize), radii.get(b.j as usize)) {
        (Some(ai), Some(aj)) => Ok((ai + aj) + b.gap),
        _ => Err(RadiiError::BondIndex {
            i: b.i,
            j: b.j,
            n: radii.len(),
        }),
    }
}

/// [`centre_distance`] of every bond, in bond order.
pub fn centre_distances(bonds: &[Bond], radii: Option<&[f64]>) -> Result<Vec<f64>, RadiiError> {
    bonds.iter().map(|b| centre_distance(b, radii)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use pairdrag_core::observe::BondClass;

    fn bond(i: u32, j: u32, gap: f64) -> Bond {
        Bond {
            i,
            j,
            gap,
            n: [1.0, 0.0, 0.0],
            f_lub: 0.0,
            f_spring: 0.0,
            in_contact: false,
            class: BondClass::Compression,
            sxy: 0.0,
            n1: 0.0,
        }
    }

    #[test]
    fn unit_radii_reproduce_the_unit_diameter_formulas_bit_for_bit() {
        assert_eq!(sphere_volume(UNIT_RADIUS).to_bits(), (PI / 6.0).to_bits());
        let radii = [UNIT_RADIUS; 3];
        for gap in [0.0, 0.01, 1e-7, 0.2499999, 0.1 + 0.2, -1e-9] {
            let b = bond(0, 2, gap);
            let r = centre_distance(&b, Some(&radii)).unwrap();
            assert_eq!(r.to_bits(), (1.0 + gap).to_bits(), "gap {gap}");
            assert_eq!(centre_distance(&b, None).unwrap().to_bits(), r.to_bits());
        }
    }

    #[test]
    fn unequal_radii_give_the_surface_to_centre_distance() {
        // diameters 1 and 1.4: a = 0.5, 0.7
        let radii = [0.7, 0.5, 0.7];
        let d = centre_distances(
            &[bond(0, 1, 0.01), bond(0, 2, 0.02), bond(1, 1, 0.0)],
            Some(&radii),
        )
        .unwrap();
        assert!((d[0] - 1.21).abs() < 1e-15 && (d[1] - 1.42).abs() < 1e-15 && d[2] == 1.0);
        // (4/3)π a³ for a = 0.7
        assert!((sphere_volume(0.7) - 4.0 / 3.0 * PI * 0.343).abs() < 1e-15);
        assert_eq!(
            centre_distance(&bond(1, 3, 0.0), Some(&radii)),
            Err(RadiiError::BondIndex { i: 1, j: 3, n: 3 })
        );
    }

    #[test]
    fn radii_are_checked() {
        assert!(check_radii(&[0.5, 0.7], 2).is_ok());
        assert_eq!(
            check_radii(&[0.5], 2),
            Err(RadiiError::Length {
                expected: 2,
                got: 1
            })
        );
        for bad in [0.0, -0.5, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                check_radii(&[0.5, bad], 2),
                Err(RadiiError::BadRadius { index: 1, .. })
            ));
        }
        assert!(all_equal(&[0.5, 0.5, 0.5]) && all_equal(&[]) && all_equal(&[0.7]));
        assert!(!all_equal(&[0.5, 0.7, 0.5]));
    }
}
