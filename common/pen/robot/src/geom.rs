//! The pen's fixed geometry: walls, floor tiles, monitored tiles and the lamp.
//!
//! Origin at the south-west corner, x east, y north, heading 0 = east, counter-clockwise
//! positive (arena.md). Tiles are indexed by column (from the west) and row (from the south).
use msgs::Tile;

/// Side of the square pen, metres.
pub const PEN_SIDE_M: f64 = 2.70;
/// Wall height, metres (only for drawings: the lamp is above the walls' reach anyway).
pub const WALL_HEIGHT_M: f64 = 0.25;
/// Side of one floor tile, metres (model: 5 x 5 tiles fill the pen).
pub const TILE_M: f64 = 0.54;
/// Tiles per side of the floor.
pub const TILES_PER_SIDE: usize = 5;
/// Home tile (grey): column 2, row 0.
pub const HOME_TILE: (usize, usize) = (2, 0);
/// Black goal tile: column 1, row 4.
pub const BLACK_TILE: (usize, usize) = (1, 4);
/// White goal tile: column 3, row 4.
pub const WHITE_TILE: (usize, usize) = (3, 4);
/// The lamp's position on the north wall, metres (at mast height, so only x and y matter).
pub const LAMP_XY: (f64, f64) = (1.35, 2.70);
/// Robot radius, metres (a 0.30 m disc).
pub const ROBOT_RADIUS_M: f64 = 0.15;

/// An axis-aligned rectangle, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    /// West edge.
    pub x0: f64,
    /// South edge.
    pub y0: f64,
    /// East edge.
    pub x1: f64,
    /// North edge.
    pub y1: f64,
}

impl Rect {
    /// True when (x, y) lies inside or on the edge.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.x0 && x <= self.x1 && y >= self.y0 && y <= self.y1
    }
    /// Centre point.
    pub fn centre(&self) -> (f64, f64) {
        (0.5 * (self.x0 + self.x1), 0.5 * (self.y0 + self.y1))
    }
}

/// The rectangle of the tile at (column, row).
pub fn tile_rect(col: usize, row: usize) -> Rect {
    Rect {
        x0: col as f64 * TILE_M,
        y0: row as f64 * TILE_M,
        x1: (col + 1) as f64 * TILE_M,
        y1: (row + 1) as f64 * TILE_M,
    }
}

/// The (column, row) of a monitored tile; `None` for [`Tile::None`].
pub fn monitored_cell(tile: Tile) -> Option<(usize, usize)> {
    match tile {
        Tile::Home => Some(HOME_TILE),
        Tile::Black => Some(BLACK_TILE),
        Tile::White => Some(WHITE_TILE),
        Tile::None => None,
    }
}

/// The monitored tile under the point (x, y) (the robot's power pickups sit at its centre:
/// model), or [`Tile::None`].
pub fn monitored_tile_at(x: f64, y: f64) -> Tile {
    for t in [Tile::Home, Tile::Black, Tile::White] {
        if let Some((c, r)) = monitored_cell(t) {
            if tile_rect(c, r).contains(x, y) {
                return t;
            }
        }
    }
    Tile::None
}

/// The part of a monitored tile the robot's centre can reach (the tile shrunk by the robot
/// radius where it touches a wall).
pub fn reachable_rect(tile: Tile) -> Option<Rect> {
    let (c, r) = monitored_cell(tile)?;
    let t = tile_rect(c, r);
    let lo = ROBOT_RADIUS_M;
    let hi = PEN_SIDE_M - ROBOT_RADIUS_M;
    Some(Rect { x0: t.x0.max(lo), y0: t.y0.max(lo), x1: t.x1.min(hi), y1: t.y1.min(hi) })
}

/// Wraps an angle into (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let mut w = a % tau;
    if w <= -std::f64::consts::PI {
        w += tau;
    } else if w > std::f64::consts::PI {
        w -= tau;
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monitored_tiles_are_where_the_spec_puts_them() {
        assert_eq!(monitored_tile_at(1.35, 0.27), Tile::Home);
        assert_eq!(monitored_tile_at(0.81, 2.43), Tile::Black);
        assert_eq!(monitored_tile_at(1.89, 2.43), Tile::White);
        // The lamp's own tile (column 2, row 4) is not monitored.
        assert_eq!(monitored_tile_at(1.35, 2.43), Tile::None);
        assert_eq!(monitored_tile_at(0.2, 0.2), Tile::None);
        let h = reachable_rect(Tile::Home).unwrap();
        assert!((h.y0 - 0.15).abs() < 1e-12 && (h.y1 - 0.54).abs() < 1e-12);
    }

    #[test]
    fn wrap_angle_stays_in_range() {
        assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-12);
        assert!((wrap_angle(7.0) - (7.0 - std::f64::consts::TAU)).abs() < 1e-12);
    }
}
