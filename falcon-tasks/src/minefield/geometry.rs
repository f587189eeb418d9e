//! Grid geometry of §7.2 and the distance/utility of §7.5: pure functions, no state.

/// Direction vectors `D[h]` for headings `h = 0..8`, clockwise from north (§7.2).
///
/// `y` grows downward, so north is `(0, −1)`: N, NE, E, SE, S, SW, W, NW.
pub const DIRECTIONS: [(i8, i8); 8] = [
    (0, -1),
    (1, -1),
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
];

/// The absolute bearing of `to` seen from `from` (§7.2), or `None` when they are the same cell.
///
/// Only the signs of `(dx, dy) = to − from` matter, not the angle:
///
/// | (dx, dy) | bearing |
/// |---|---|
/// | (0, <0) | 0 |
/// | (>0, <0) | 1 |
/// | (>0, 0) | 2 |
/// | (>0, >0) | 3 |
/// | (0, >0) | 4 |
/// | (<0, >0) | 5 |
/// | (<0, 0) | 6 |
/// | (<0, <0) | 7 |
///
/// ```
/// assert_eq!(falcon_tasks::minefield::absolute_bearing((5, 5), (6, 0)), Some(1)); // nearly north, still NE
/// assert_eq!(falcon_tasks::minefield::absolute_bearing((5, 5), (5, 5)), None);
/// ```
pub const fn absolute_bearing(from: (u8, u8), to: (u8, u8)) -> Option<u8> {
    let dx = to.0 as i16 - from.0 as i16;
    let dy = to.1 as i16 - from.1 as i16;
    match (dx.signum(), dy.signum()) {
        (0, -1) => Some(0),
        (1, -1) => Some(1),
        (1, 0) => Some(2),
        (1, 1) => Some(3),
        (0, 1) => Some(4),
        (-1, 1) => Some(5),
        (-1, 0) => Some(6),
        (-1, -1) => Some(7),
        _ => None,
    }
}

/// The initial heading for an absolute bearing (§7.2): bearings 1 and 7 snap to 0 (north),
/// 3 and 5 to 4 (south); 0, 2, 4 and 6 are kept. The bearing is taken modulo 8.
///
/// ```
/// assert_eq!(falcon_tasks::minefield::snap_heading(7), 0);
/// assert_eq!(falcon_tasks::minefield::snap_heading(6), 6);
/// ```
pub const fn snap_heading(bearing: u8) -> u8 {
    match bearing % 8 {
        1 | 7 => 0,
        3 | 5 => 4,
        b => b,
    }
}

/// The relative bearing `b_rel = (b_abs − h + 8) mod 8` (§7.3). Both arguments are taken
/// modulo 8.
///
/// ```
/// // Heading east (2), target to the north (0): the target is on the left (6).
/// assert_eq!(falcon_tasks::minefield::relative_bearing(0, 2), 6);
/// ```
pub const fn relative_bearing(absolute: u8, heading: u8) -> u8 {
    (absolute % 8 + 8 - heading % 8) % 8
}

/// Chebyshev distance `max(|dx|, |dy|)` between two cells (§7.5): the number of
/// 8-direction moves between them on an empty grid.
///
/// ```
/// assert_eq!(falcon_tasks::minefield::chebyshev((0, 0), (3, 7)), 7);
/// ```
pub const fn chebyshev(a: (u8, u8), b: (u8, u8)) -> u16 {
    let dx = a.0.abs_diff(b.0);
    let dy = a.1.abs_diff(b.1);
    if dx > dy { dx as u16 } else { dy as u16 }
}

/// The utility `1 / (1 + rd)` of a cell at Chebyshev distance `rd` from the target, Eq. (19)
/// (§7.5, \[R\]'s default "EXP" reward type). It is 1 on the target.
///
/// ```
/// assert_eq!(falcon_tasks::minefield::utility(0), 1.0);
/// assert_eq!(falcon_tasks::minefield::utility(3), 0.25);
/// ```
pub const fn utility(rd: u16) -> f32 {
    1.0 / (1.0 + rd as f32)
}

/// The heading after action `a`: `(h + a − 2) mod 8` (§7.4). `a` must be `< ACTIONS`.
pub(crate) const fn turn(heading: u8, action: u8) -> u8 {
    (heading % 8 + action % 8 + 6) % 8
}

/// The direction of sonar `i` (0 = left .. 4 = right) for heading `h`: `(h + i − 2) mod 8`
/// (§7.3). It is the same fan as the actions.
pub(crate) const fn sonar_direction(heading: u8, sonar: u8) -> u8 {
    turn(heading, sonar)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directions_are_clockwise_from_north_with_y_down() {
        // N, NE, E, SE, S, SW, W, NW as listed in §7.2.
        assert_eq!(DIRECTIONS[0], (0, -1));
        assert_eq!(DIRECTIONS[2], (1, 0));
        assert_eq!(DIRECTIONS[4], (0, 1));
        assert_eq!(DIRECTIONS[6], (-1, 0));
        // Opposite headings (h and h + 4) point in opposite directions.
        for h in 0..4 {
            let (a, b) = (DIRECTIONS[h], DIRECTIONS[h + 4]);
            assert_eq!((a.0 + b.0, a.1 + b.1), (0, 0));
        }
        // Every step moves exactly one cell in Chebyshev distance.
        for (dx, dy) in DIRECTIONS {
            assert_eq!(dx.abs().max(dy.abs()), 1);
        }
    }

    #[test]
    fn absolute_bearing_matches_the_sign_table() {
        let from = (5, 5);
        // One target per row of the §7.2 table, deliberately at uneven angles.
        let rows = [
            ((5, 2), 0),  // (0, <0)
            ((8, 1), 1),  // (>0, <0)
            ((9, 5), 2),  // (>0, 0)
            ((6, 6), 3),  // (>0, >0)
            ((5, 9), 4),  // (0, >0)
            ((0, 15), 5), // (<0, >0)
            ((1, 5), 6),  // (<0, 0)
            ((0, 0), 7),  // (<0, <0)
        ];
        for (to, bearing) in rows {
            assert_eq!(absolute_bearing(from, to), Some(bearing), "to {to:?}");
        }
        // Only the signs matter: almost due north but one column east is still NE.
        assert_eq!(absolute_bearing((5, 15), (6, 0)), Some(1));
        assert_eq!(absolute_bearing((0, 5), (15, 4)), Some(1));
        // No row for the same cell.
        assert_eq!(absolute_bearing(from, from), None);
    }

    #[test]
    fn initial_heading_snaps_diagonals_to_north_or_south() {
        // b ∈ {1, 7} → 0; b ∈ {3, 5} → 4; otherwise h = b (§7.2).
        let expected = [0, 0, 2, 4, 4, 4, 6, 0];
        for (b, h) in expected.into_iter().enumerate() {
            assert_eq!(snap_heading(b as u8), h, "bearing {b}");
        }
    }

    #[test]
    fn relative_bearing_is_absolute_minus_heading_mod_8() {
        for b in 0..8u8 {
            for h in 0..8u8 {
                let want = ((b as i16 - h as i16).rem_euclid(8)) as u8;
                assert_eq!(relative_bearing(b, h), want);
            }
        }
        assert_eq!(relative_bearing(0, 2), 6); // facing east, target north: on the left
        assert_eq!(relative_bearing(1, 7), 2); // facing NW, target NE: on the right
        assert_eq!(relative_bearing(3, 3), 0); // dead ahead
        assert_eq!(relative_bearing(0, 4), 4); // behind
    }

    #[test]
    fn turn_follows_h_plus_a_minus_2() {
        assert_eq!(turn(0, 0), 6);
        assert_eq!(turn(0, 1), 7);
        assert_eq!(turn(0, 2), 0);
        assert_eq!(turn(0, 3), 1);
        assert_eq!(turn(0, 4), 2);
        assert_eq!(turn(7, 4), 1);
        assert_eq!(turn(1, 0), 7);
        assert_eq!(sonar_direction(2, 0), 0);
    }

    #[test]
    fn chebyshev_and_utility() {
        assert_eq!(chebyshev((0, 0), (3, 7)), 7);
        assert_eq!(chebyshev((5, 5), (2, 4)), 3);
        assert_eq!(chebyshev((4, 4), (4, 4)), 0);
        assert_eq!(chebyshev((31, 0), (0, 31)), 31);
        assert_eq!(utility(0), 1.0);
        assert_eq!(utility(1), 0.5);
        assert_eq!(utility(3), 0.25);
        assert_eq!(utility(4), 0.2);
        assert_eq!(utility(9), 0.1);
    }
}
