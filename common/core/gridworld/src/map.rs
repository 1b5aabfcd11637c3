//! Maps as data: the text format, its parser, typed errors and the built-in maps.
//!
//! # Format
//!
//! ```text
//! # a comment (lines starting with '#'; blank lines are ignored too)
//! name = woods1          # optional header line
//! topology = toroidal    # or `bounded`; required unless given by the caller
//! .....
//! .OOF.
//! ```
//!
//! Header lines (`key = value`, a value may be followed by a `# comment`)
//! come before the grid. Grid rows use `.` empty,
//! `O` rock, `F` food, `E` energy, `M` maintenance, `K` key; all rows must
//! have the same width. Row 0 is the top (North), column 0 the left (West).
//! Trailing whitespace (and `\r`) is ignored; anything else unexpected is an
//! error naming the line and the column (1-based, in characters).
//!
//! In a bounded map a move off the edge is blocked and a neighbour beyond the
//! edge is sensed as rock (the spec's bounded maps have a rock border anyway).

use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Largest number of rows or columns a map may have; keeps the optimum
/// computation (which is quadratic in the number of cells) bounded.
pub const MAX_SIDE: usize = 256;

/// What a cell holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Tile {
    /// `.`: walkable, a possible trial start.
    Empty,
    /// `O`: blocks movement.
    Rock,
    /// `F`: food goal.
    Food,
    /// `E`: energy goal.
    Energy,
    /// `M`: maintenance goal.
    Maintenance,
    /// `K`: key (walkable, not terminal; sets the key bit).
    Key,
}

impl Tile {
    /// All tiles, in the order of their map characters `. O F E M K`.
    pub const ALL: [Tile; 6] = [Tile::Empty, Tile::Rock, Tile::Food, Tile::Energy, Tile::Maintenance, Tile::Key];

    /// The map character of this tile.
    pub fn to_char(self) -> char {
        match self {
            Tile::Empty => '.',
            Tile::Rock => 'O',
            Tile::Food => 'F',
            Tile::Energy => 'E',
            Tile::Maintenance => 'M',
            Tile::Key => 'K',
        }
    }

    /// The tile of a map character, if it is one.
    pub fn from_char(c: char) -> Option<Tile> {
        Tile::ALL.into_iter().find(|t| t.to_char() == c)
    }
}

/// Whether the map wraps around at its edges.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Topology {
    /// Wraps in both axes (Woods worlds).
    Toroidal,
    /// Edges block (Maze5, Maze5em).
    Bounded,
}

impl Topology {
    /// The header spelling: `toroidal` or `bounded`.
    pub fn name(self) -> &'static str {
        match self {
            Topology::Toroidal => "toroidal",
            Topology::Bounded => "bounded",
        }
    }
}

/// A cell position: row 0 is North, column 0 is West.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Pos {
    /// Row, from the top.
    pub row: usize,
    /// Column, from the left.
    pub col: usize,
}

impl Pos {
    /// A position.
    pub fn new(row: usize, col: usize) -> Pos {
        Pos { row, col }
    }
}

impl fmt::Display for Pos {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({}, {})", self.row, self.col)
    }
}

/// What is wrong at a place in a map text.
#[derive(Clone, Debug, PartialEq, Eq, Error)]
pub enum ParseErrorKind {
    /// A grid character that is not one of `. O F E M K`.
    #[error("unknown cell {0:?} (expected one of . O F E M K)")]
    UnknownTile(char),
    /// A grid row of another width than the first one.
    #[error("row has {found} cells, the first row has {expected}")]
    RaggedRow {
        /// Width of the first row.
        expected: usize,
        /// Width of this row.
        found: usize,
    },
    /// A header key other than `name` or `topology`.
    #[error("unknown header key {0:?} (expected `name` or `topology`)")]
    UnknownKey(String),
    /// A header key given twice.
    #[error("header key {0:?} given twice")]
    DuplicateKey(String),
    /// A `topology` value other than `toroidal` or `bounded`.
    #[error("unknown topology {0:?} (expected `toroidal` or `bounded`)")]
    BadTopology(String),
    /// A header line after the first grid row.
    #[error("header line after the grid started")]
    HeaderAfterGrid,
    /// No `topology` header and none given by the caller.
    #[error("no `topology = toroidal|bounded` header")]
    MissingTopology,
    /// The header says one topology, the caller another.
    #[error("header says topology {header}, caller asked for {requested}")]
    TopologyConflict {
        /// From the header.
        header: &'static str,
        /// From the caller.
        requested: &'static str,
    },
    /// No grid rows at all.
    #[error("no grid rows")]
    NoGrid,
    /// More rows or columns than [`MAX_SIDE`].
    #[error("map is {rows}x{cols}, larger than the limit of {MAX_SIDE} per side")]
    TooLarge {
        /// Rows found (so far).
        rows: usize,
        /// Columns found.
        cols: usize,
    },
}

/// A malformed map: where (file if known, 1-based line and column) and what.
#[derive(Clone, Debug, PartialEq, Eq, Error)]
#[error("{}:{line}:{column}: {kind}", self.source_name())]
pub struct ParseError {
    /// The file the text came from, when loaded from a path.
    pub file: Option<PathBuf>,
    /// 1-based line number.
    pub line: usize,
    /// 1-based column number (characters).
    pub column: usize,
    /// What is wrong.
    pub kind: ParseErrorKind,
}

impl ParseError {
    fn source_name(&self) -> String {
        match &self.file {
            Some(p) => p.display().to_string(),
            None => "<map>".to_string(),
        }
    }
}

/// Failure to load a map file.
#[derive(Debug, Error)]
pub enum MapError {
    /// The file could not be read.
    #[error("cannot read map file {}: {source}", path.display())]
    Io {
        /// The path given.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file was read but is malformed.
    #[error(transparent)]
    Parse(#[from] ParseError),
}

/// A rectangular grid of tiles with a topology and a name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Map {
    name: String,
    topology: Topology,
    rows: usize,
    cols: usize,
    tiles: Vec<Tile>,
}

/// The maps of the spec, as `(name, text)`, embedded from `maps/*.txt`.
pub const BUILTIN_MAPS: [(&str, &str); 6] = [
    ("woods1", include_str!("../maps/woods1.txt")),
    ("woods1-key", include_str!("../maps/woods1-key.txt")),
    ("woods1e", include_str!("../maps/woods1e.txt")),
    ("woods1em", include_str!("../maps/woods1em.txt")),
    ("maze5", include_str!("../maps/maze5.txt")),
    ("maze5em", include_str!("../maps/maze5em.txt")),
];

impl Map {
    /// Parses a map text that carries its own `topology` header.
    pub fn parse(text: &str) -> Result<Map, ParseError> {
        parse_impl(text, None, None)
    }

    /// Parses a map text, with the topology given by the caller (a header,
    /// if present, must agree).
    pub fn parse_with_topology(text: &str, topology: Topology) -> Result<Map, ParseError> {
        parse_impl(text, Some(topology), None)
    }

    /// Reads and parses a map file; errors name the file. Without a `name`
    /// header the map is named after the file stem.
    pub fn load(path: impl AsRef<Path>) -> Result<Map, MapError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| MapError::Io { path: path.to_path_buf(), source })?;
        let mut map = parse_impl(&text, None, Some(path))?;
        if map.name.is_empty() {
            map.name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        }
        Ok(map)
    }

    /// A built-in map by name (see [`BUILTIN_MAPS`]).
    pub fn builtin(name: &str) -> Option<Map> {
        let (_, text) = BUILTIN_MAPS.iter().find(|(n, _)| *n == name)?;
        // The embedded texts are fixed at compile time and covered by tests.
        Map::parse(text).ok()
    }

    /// The map's name (from its header or file; may be empty).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Toroidal or bounded.
    pub fn topology(&self) -> Topology {
        self.topology
    }
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }
    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }
    /// The tile at `pos`, or `None` outside the grid.
    pub fn tile(&self, pos: Pos) -> Option<Tile> {
        (pos.row < self.rows && pos.col < self.cols).then(|| self.tiles[pos.row * self.cols + pos.col])
    }
    /// All tiles, row-major.
    pub fn tiles(&self) -> &[Tile] {
        &self.tiles
    }
    /// Positions holding `tile`, row-major.
    pub fn positions_of(&self, tile: Tile) -> Vec<Pos> {
        self.tiles
            .iter()
            .enumerate()
            .filter(|(_, t)| **t == tile)
            .map(|(i, _)| Pos::new(i / self.cols, i % self.cols))
            .collect()
    }
    /// Whether any cell holds `tile`.
    pub fn contains(&self, tile: Tile) -> bool {
        self.tiles.contains(&tile)
    }
    /// The distinct tiles present, in [`Tile::ALL`] order.
    pub fn kinds(&self) -> Vec<Tile> {
        Tile::ALL.into_iter().filter(|t| self.contains(*t)).collect()
    }

    /// The neighbour of `pos` in direction `dir` (0..7 clockwise from North),
    /// wrapping on a torus; `None` off the edge of a bounded map.
    pub fn neighbour(&self, pos: Pos, dir: usize) -> Option<Pos> {
        let (dr, dc) = *crate::DIRECTIONS.get(dir)?;
        let (r, c) = (pos.row as isize + dr, pos.col as isize + dc);
        let (rows, cols) = (self.rows as isize, self.cols as isize);
        match self.topology {
            Topology::Toroidal => Some(Pos::new(r.rem_euclid(rows) as usize, c.rem_euclid(cols) as usize)),
            Topology::Bounded => {
                ((0..rows).contains(&r) && (0..cols).contains(&c)).then(|| Pos::new(r as usize, c as usize))
            }
        }
    }
}

impl fmt::Display for Map {
    /// Writes the map back in the text format (round-trips through [`Map::parse`]).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if !self.name.is_empty() {
            writeln!(f, "name = {}", self.name)?;
        }
        writeln!(f, "topology = {}", self.topology.name())?;
        for row in self.tiles.chunks(self.cols) {
            let line: String = row.iter().map(|t| t.to_char()).collect();
            writeln!(f, "{line}")?;
        }
        Ok(())
    }
}

fn parse_impl(text: &str, topology: Option<Topology>, file: Option<&Path>) -> Result<Map, ParseError> {
    let mut p = MapParser { file, name: None, header_topology: None, tiles: Vec::new(), cols: 0, rows: 0 };
    let mut last_line = 0usize;
    for (idx, raw) in text.lines().enumerate() {
        let line_no = idx + 1;
        last_line = line_no;
        let line = raw.trim_end();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        match line.find('=') {
            Some(eq) => p.header_line(line_no, line, eq)?,
            None => p.grid_line(line_no, line)?,
        }
    }
    if p.rows == 0 {
        return Err(p.err(last_line.max(1), 1, ParseErrorKind::NoGrid));
    }
    let topology = match (p.header_topology, topology) {
        (Some((h, _, _)), None) => h,
        (None, Some(t)) => t,
        (Some((h, l, c)), Some(t)) => {
            if h != t {
                return Err(p.err(l, c, ParseErrorKind::TopologyConflict { header: h.name(), requested: t.name() }));
            }
            h
        }
        (None, None) => return Err(p.err(1, 1, ParseErrorKind::MissingTopology)),
    };
    Ok(Map { name: p.name.unwrap_or_default(), topology, rows: p.rows, cols: p.cols, tiles: p.tiles })
}

/// What [`parse_impl`] has read so far: the header's keys (the topology with its line and
/// column) and the grid's rows.
struct MapParser<'a> {
    file: Option<&'a Path>,
    name: Option<String>,
    header_topology: Option<(Topology, usize, usize)>,
    tiles: Vec<Tile>,
    cols: usize,
    rows: usize,
}

impl MapParser<'_> {
    fn err(&self, line: usize, column: usize, kind: ParseErrorKind) -> ParseError {
        ParseError { file: self.file.map(Path::to_path_buf), line, column, kind }
    }

    /// A `key = value` header line (`eq` the byte index of its `=`).
    fn header_line(&mut self, line_no: usize, line: &str, eq: usize) -> Result<(), ParseError> {
        if self.rows > 0 {
            return Err(self.err(line_no, 1, ParseErrorKind::HeaderAfterGrid));
        }
        let key = line[..eq].trim();
        // A value may carry a trailing `# comment`.
        let value_part = &line[eq + 1..];
        let value_part = value_part.split('#').next().unwrap_or("");
        let value = value_part.trim();
        let value_col =
            line[..eq + 1].chars().count() + value_part.chars().take_while(|c| c.is_whitespace()).count() + 1;
        match key {
            "name" => {
                if self.name.is_some() {
                    return Err(self.err(line_no, 1, ParseErrorKind::DuplicateKey(key.into())));
                }
                self.name = Some(value.to_string());
            }
            "topology" => {
                if self.header_topology.is_some() {
                    return Err(self.err(line_no, 1, ParseErrorKind::DuplicateKey(key.into())));
                }
                let t = match value {
                    "toroidal" => Topology::Toroidal,
                    "bounded" => Topology::Bounded,
                    other => return Err(self.err(line_no, value_col, ParseErrorKind::BadTopology(other.into()))),
                };
                self.header_topology = Some((t, line_no, value_col));
            }
            other => return Err(self.err(line_no, 1, ParseErrorKind::UnknownKey(other.into()))),
        }
        Ok(())
    }

    /// A row of the grid: every character a tile, as wide as the first row.
    fn grid_line(&mut self, line_no: usize, line: &str) -> Result<(), ParseError> {
        let mut width = 0usize;
        for (ci, ch) in line.chars().enumerate() {
            let tile = Tile::from_char(ch).ok_or_else(|| self.err(line_no, ci + 1, ParseErrorKind::UnknownTile(ch)))?;
            self.tiles.push(tile);
            width += 1;
        }
        if self.rows == 0 {
            self.cols = width;
        } else if width != self.cols {
            let (expected, found) = (self.cols, width);
            return Err(self.err(line_no, width.min(expected) + 1, ParseErrorKind::RaggedRow { expected, found }));
        }
        self.rows += 1;
        if self.rows > MAX_SIDE || self.cols > MAX_SIDE {
            return Err(self.err(line_no, 1, ParseErrorKind::TooLarge { rows: self.rows, cols: self.cols }));
        }
        Ok(())
    }
}
