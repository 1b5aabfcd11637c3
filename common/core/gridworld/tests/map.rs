//! Map format, errors, built-ins, loading from a path, problem validation.

use gridworld::map::BUILTIN_MAPS;
use gridworld::{
    optimum, CellWidth, Environment, Map, MapError, ParseErrorKind, Pos, Problem, ProblemError, ProblemKind, Tile,
    Topology,
};

#[test]
fn builtin_maps_parse_and_round_trip() {
    for (name, _) in BUILTIN_MAPS {
        let m = Map::builtin(name).unwrap();
        assert_eq!(m.name(), name);
        assert_eq!(Map::parse(&m.to_string()).unwrap(), m);
    }
    let w = Map::builtin("woods1").unwrap();
    assert_eq!((w.rows(), w.cols(), w.topology()), (5, 5, Topology::Toroidal));
    assert_eq!(w.tile(Pos::new(1, 3)), Some(Tile::Food));
    assert_eq!(w.positions_of(Tile::Empty).len(), 16);
    let m = Map::builtin("maze5em").unwrap();
    assert_eq!(m.topology(), Topology::Bounded);
    assert_eq!(m.positions_of(Tile::Energy), vec![Pos::new(1, 1)]);
    assert_eq!(m.positions_of(Tile::Maintenance), vec![Pos::new(7, 1)]);
    assert_eq!(m.positions_of(Tile::Food), vec![Pos::new(1, 7)]);
    assert_eq!(Map::builtin("woods1-key").unwrap().tile(Pos::new(1, 1)), Some(Tile::Key));
    assert!(Map::builtin("nope").is_none());
}

fn kind_at(text: &str) -> (usize, usize, ParseErrorKind) {
    let e = Map::parse(text).unwrap_err();
    (e.line, e.column, e.kind)
}

#[test]
fn malformed_maps_name_line_and_column() {
    let (l, c, k) = kind_at("# c\ntopology = toroidal\n...\n..X\n");
    assert_eq!((l, c, k), (4, 3, ParseErrorKind::UnknownTile('X')));
    let (l, c, k) = kind_at("topology = bounded\n....\n..\n");
    assert_eq!((l, c, k), (3, 3, ParseErrorKind::RaggedRow { expected: 4, found: 2 }));
    let (l, c, k) = kind_at("topology = round\n...\n");
    assert_eq!((l, c, k), (1, 12, ParseErrorKind::BadTopology("round".into())));
    let (l, c, k) = kind_at("\n\n...\n");
    assert_eq!((l, c, k), (1, 1, ParseErrorKind::MissingTopology));
    let (l, _, k) = kind_at("topology = bounded\n...\nname = late\n");
    assert_eq!((l, k), (3, ParseErrorKind::HeaderAfterGrid));
    let (l, _, k) = kind_at("colour = red\n...\n");
    assert_eq!((l, k), (1, ParseErrorKind::UnknownKey("colour".into())));
    let (_, _, k) = kind_at("topology = bounded\n");
    assert_eq!(k, ParseErrorKind::NoGrid);
    let (_, _, k) = kind_at("topology = bounded\ntopology = bounded\n.\n");
    assert_eq!(k, ParseErrorKind::DuplicateKey("topology".into()));
    let e = Map::parse("topology = toroidal\n.O\n.Q\n").unwrap_err();
    assert_eq!(e.to_string(), "<map>:3:2: unknown cell 'Q' (expected one of . O F E M K)");
    // Header-less grids take the caller's topology; a conflicting header is an error.
    assert_eq!(Map::parse_with_topology(".F\n", Topology::Bounded).unwrap().topology(), Topology::Bounded);
    let e = Map::parse_with_topology("topology = toroidal\n.F\n", Topology::Bounded).unwrap_err();
    assert!(matches!(e.kind, ParseErrorKind::TopologyConflict { .. }));
    let big = format!("topology = bounded\n{}\n", ".".repeat(300));
    assert!(matches!(kind_at(&big).2, ParseErrorKind::TooLarge { .. }));
}

/// A file in the temp dir that removes itself.
struct TempFile(std::path::PathBuf);
impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}
fn temp_file(name: &str, text: &str) -> TempFile {
    let path = std::env::temp_dir().join(format!("lcsbot-gridworld-{}-{name}", std::process::id()));
    std::fs::write(&path, text).unwrap();
    TempFile(path)
}

#[test]
fn maps_load_from_a_path() {
    let f = temp_file("corridor.txt", "topology = bounded\n..F\n");
    let m = Map::load(&f.0).unwrap();
    assert_eq!(m.name(), f.0.file_stem().unwrap().to_string_lossy());
    let p = Problem::with_map(ProblemKind::Woods1, m).unwrap();
    assert_eq!(optimum(&p).steps_mean, 1.5);
    let mut env = Environment::new(p);
    assert_eq!(env.start_cells(), vec![Pos::new(0, 0), Pos::new(0, 1)]);

    let bad = temp_file("bad.txt", "topology = bounded\n..F\n.?.\n");
    match Map::load(&bad.0) {
        Err(MapError::Parse(e)) => {
            assert_eq!((e.line, e.column), (3, 2));
            assert_eq!(e.file.as_deref(), Some(bad.0.as_path()));
            assert!(e.to_string().starts_with(&format!("{}:3:2:", bad.0.display())));
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
    let missing = std::env::temp_dir().join("lcsbot-gridworld-does-not-exist.txt");
    assert!(matches!(Map::load(&missing), Err(MapError::Io { .. })));
    let _ = env.reset_with(gridworld::TrialSetup { start: Pos::new(0, 0), energy: 0.0, need: 0.0 });
}

#[test]
fn problems_check_their_maps_and_parameters() {
    let with_e = Map::builtin("woods1e").unwrap();
    assert!(matches!(
        Problem::with_map(ProblemKind::Woods1, with_e.clone()),
        Err(ProblemError::UnexpectedTile { tile: Tile::Energy, .. })
    ));
    assert!(matches!(
        Problem::with_map(ProblemKind::KeyDoor, Map::builtin("woods1").unwrap()),
        Err(ProblemError::MissingTile { tile: Tile::Key, .. })
    ));
    let no_start = Map::parse("topology = bounded\nOF\n").unwrap();
    assert!(matches!(Problem::with_map(ProblemKind::Woods1, no_start), Err(ProblemError::NoStartCell(_))));
    // 2 bits: fine up to four kinds, not with M.
    assert!(Problem::new(ProblemKind::Woods1emType1).with_cell_width(CellWidth::Two).is_err());
    assert!(Problem::new(ProblemKind::KeyDoor).with_cell_width(CellWidth::Two).is_ok());
    let zcs = |k| Problem::new(k).with_narrowest_cell_width().cell_width();
    assert_eq!(zcs(ProblemKind::Woods1eType1), CellWidth::Two);
    assert_eq!(zcs(ProblemKind::Maze5), CellWidth::Two);
    assert_eq!(zcs(ProblemKind::Woods1emType1), CellWidth::Three);
    assert_eq!(zcs(ProblemKind::Maze5emType1), CellWidth::Three);
    assert_eq!(Problem::new(ProblemKind::Woods1).cell_width(), CellWidth::Three);
    assert!(matches!(Problem::new(ProblemKind::Woods1).with_step_limit(0), Err(ProblemError::BadStepLimit(0))));
    assert!(Problem::new(ProblemKind::Woods1eType2).with_move_cost(-0.1).is_err());
    assert!(Problem::new(ProblemKind::Woods1eType2).with_move_cost(f64::NAN).is_err());
    // Perception lengths: 24 + extras, 16 + extras with 2 bits.
    assert_eq!(Problem::new(ProblemKind::Woods1).perception_len(), 24);
    assert_eq!(Problem::new(ProblemKind::KeyDoor).perception_len(), 25);
    assert_eq!(Problem::new(ProblemKind::Woods1emType2).perception_len(), 26);
    assert_eq!(zcs_len(ProblemKind::Woods1eType1), 17);
    let params = Problem::new(ProblemKind::Maze5emType1).params();
    assert_eq!(
        (params.map.as_str(), params.cell_bits, params.perception_bits, params.step_limit),
        ("maze5em", 3, 26, 200)
    );
    assert_eq!(params.topology, Topology::Bounded);
    // Default move costs.
    assert_eq!(Problem::new(ProblemKind::Woods1eType1).move_cost(), 0.0);
    assert_eq!(Problem::new(ProblemKind::Woods1eType3).move_cost(), 0.01);
    assert_eq!(Problem::new(ProblemKind::Woods1emType2).move_cost(), 0.01);
}

fn zcs_len(k: ProblemKind) -> usize {
    Problem::new(k).with_narrowest_cell_width().perception_len()
}

#[test]
fn problem_names() {
    for k in ProblemKind::ALL {
        assert_eq!(k.name().parse::<ProblemKind>(), Ok(k));
        let json_name = k.name();
        // Every built-in problem has its optimum with no cut-offs.
        let o = optimum(&Problem::new(k));
        assert_eq!(o.cut_off_fraction, 0.0, "{json_name}");
        assert!(o.steps_mean > 1.0 && o.reward_mean > 700.0, "{json_name}");
    }
    let e = "woods2".parse::<ProblemKind>().unwrap_err();
    assert!(e.to_string().contains("woods1e-type3") && e.to_string().contains("maze5em-type1"));
}
