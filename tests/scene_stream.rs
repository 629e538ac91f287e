//! The line-at-a-time scene reader (`src/scene/stream.rs`) against the `toml` crate.
//!
//! A TOML scene's `[[sphere]]` and `[[box]]` tables are read directly when they are in the
//! simple form, checked alone when not, and the whole file is read as one document when it
//! has a multi-line string. These tests write one random scene in the forms that take each
//! path and check that every path gives the same objects, bit for bit, and the same
//! messages, byte for byte: errors at the same line, column and field path (`sphere[k]`
//! counts the tables before it, whichever way they were read), warnings the same.

mod common;

use std::fmt::Write as _;

use tracer::scene::Scene;

/// The xorshift generator the other tests use, for scenes that are the same every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }

    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A number's text in one of the forms TOML allows, chosen at random; now and then out
/// of the scene's range (`|x| > 1e6`) or in a form only the `toml` crate reads, and if
/// `syntax`, one it refuses (`1e400`: a syntax error).
fn number(rng: &mut Rng, lo: f64, hi: f64, syntax: bool) -> String {
    let x = lo + (hi - lo) * rng.unit();
    // Out of range about once in 200 numbers, so that many scenes are read whole.
    let rare = rng.below(25) == 0;
    match rng.below(16) {
        0 => format!("{}", x.round() as i64),
        1 => format!("{x:.17e}"),
        2 => format!("{x:E}"),
        3 => format!("{:.3}", x),
        4 => "-0".to_string(),
        5 => "-0.0".to_string(),
        6 => format!("{:.0}e0{}", x * 10.0, 1 + rng.below(3)),
        7 if x >= 0.0 => format!("+{x}"),
        // 30 significant digits: more than an f64 holds, rounded once.
        8 => format!("{:.29e}", x),
        // Forms only the `toml` crate reads: an underscore, a huge exponent.
        // A thousand times x, written `12_345`.
        9 if (x * 1000.0).abs() >= 1000.0 => {
            let n = (x * 1000.0) as i64;
            format!("{}_{:03}", n / 1000, (n % 1000).abs())
        }
        10 if syntax && rare => "1e400".to_string(),
        // Out of range now and then: the scene's checks refuse it.
        11 if rare => format!("{}", 1e6 + 1.0 + rng.unit()),
        12 if rare => "1000000".to_string(),
        _ => format!("{x:?}"),
    }
}

/// One object's `key = value` lines (without the header), and whether it is a sphere.
fn object(rng: &mut Rng, syntax: bool) -> (bool, Vec<(String, String)>) {
    let point = |rng: &mut Rng, lo, hi| {
        format!(
            "[{}, {}, {}]",
            number(rng, lo, hi, syntax),
            number(rng, lo, hi, syntax),
            number(rng, lo, hi, syntax)
        )
    };
    let sphere = rng.below(2) == 0;
    let mut fields = Vec::new();
    if sphere {
        fields.push(("center".to_string(), point(rng, -50.0, 50.0)));
        let radius = match rng.below(80) {
            0 => "-1".to_string(),
            1 => "0".to_string(),
            // Any form but a zero, which is the mistake above.
            _ => loop {
                let r = number(rng, 1e-3, 5.0, syntax);
                if r.parse::<f64>().map_or(true, |r| r > 0.0) {
                    break r;
                }
            },
        };
        fields.push(("radius".to_string(), radius));
    } else {
        let min = point(rng, -50.0, 0.0);
        let max = if rng.below(60) == 0 {
            point(rng, -80.0, -60.0) // below min: refused
        } else {
            point(rng, 0.5, 50.0)
        };
        fields.push(("min".to_string(), min));
        fields.push(("max".to_string(), max));
    }
    match rng.below(6) {
        0 => {}
        1 => fields.push(("color".to_string(), "[255, 128, 0]".to_string())),
        2 => fields.push(("color".to_string(), point(rng, 0.0, 3.0))),
        _ => fields.push(("color".to_string(), point(rng, 0.0, 1.0))),
    }
    // Now and then a mistake: a key missing, misspelt, a short array, a string, and if
    // `syntax`, a key given twice (a syntax error).
    match rng.below(120) {
        0 => {
            fields.remove(0);
        }
        1 => fields[0].0.push('s'),
        2 if syntax => fields.push(fields[0].clone()),
        3 => fields[0].1 = "[1, 2]".to_string(),
        4 => fields[0].1 = "\"1\"".to_string(),
        _ => {}
    }
    (sphere, fields)
}

/// How the object tables of one scene are written.
#[derive(Clone, Copy, PartialEq)]
enum Form {
    /// `[[sphere]]` and `key = value`, read directly.
    Tables,
    /// The same lines with a trailing comma in each array: every table is checked alone,
    /// and its lines and columns are those of [`Form::Tables`] up to the comma.
    Commas,
    /// The same lines, with a `[slab2d]` ray whose label is a multi-line string at the
    /// end: the whole file is read as one document.
    Whole,
    /// `sphere = [{ … }, …]` and `box = [{ … }, …]` before any table: read by the
    /// `toml` crate as part of the rest of the file.
    Inline,
}

/// The text of a random scene of `n` objects in `form`, with `\r\n` line ends if `crlf`,
/// and syntax errors now and then if `syntax`.
fn scene(seed: u64, n: usize, form: Form, crlf: bool, syntax: bool) -> String {
    let mut rng = Rng(seed);
    let objects: Vec<_> = (0..n).map(|_| object(&mut rng, syntax)).collect();
    let camera_at = rng.below(n as u64 + 1) as usize;
    let camera = "[camera]\neye = [0, 1, 60]\ncoi = [0, 0, 0]\nresolution = [8, 6]\n";
    let mut text = String::from("background = [0.1, 0.1, 0.2]\n# a comment\n\n");
    if form == Form::Inline {
        for (want_sphere, key) in [(true, "sphere"), (false, "box")] {
            let tables: Vec<String> = objects
                .iter()
                .filter(|(sphere, _)| *sphere == want_sphere)
                .map(|(_, fields)| {
                    let kv: Vec<String> =
                        fields.iter().map(|(k, v)| format!("{k} = {v}")).collect();
                    format!("{{ {} }}", kv.join(", "))
                })
                .collect();
            if !tables.is_empty() {
                writeln!(text, "{key} = [\n  {},\n]", tables.join(",\n  ")).unwrap();
            }
        }
        text.push_str(camera);
    } else {
        for (k, (sphere, fields)) in objects.iter().enumerate() {
            if k == camera_at {
                text.push_str(camera);
            }
            text.push_str(if *sphere {
                "[[sphere]]\n"
            } else {
                "[[box]]   # a box\n"
            });
            for (key, value) in fields {
                let value = match (form, value.strip_suffix(']')) {
                    (Form::Commas, Some(open)) => format!("{open},]"),
                    _ => value.clone(),
                };
                writeln!(text, "{key} = {value}").unwrap();
            }
            if k % 3 == 0 {
                text.push_str("  # between fields\n\n");
            }
        }
        if camera_at == n {
            text.push_str(camera);
        }
        if form == Form::Whole {
            text.push_str(
                "[slab2d]\n[[slab2d.ray]]\norigin = [0, 0]\ndir = [1, 1]\nlabel = \"\"\"diag\"\"\"\n",
            );
        }
    }
    if crlf {
        text = text.replace('\n', "\r\n");
    }
    text
}

/// Every sphere and box of a scene as bits, and its warnings: what two reads must agree on.
type Contents = (Vec<[u64; 7]>, Vec<[u64; 9]>, Vec<String>);

/// A scene's [`Contents`].
fn contents(scene: &Scene) -> Contents {
    let bits = |v: glam::DVec3| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
    let spheres = scene
        .spheres
        .iter()
        .map(|s| {
            let [a, b, c] = bits(s.center);
            let [r, g, bl] = bits(s.color);
            [a, b, c, s.radius.to_bits(), r, g, bl]
        })
        .collect();
    let boxes = scene
        .boxes
        .iter()
        .map(|b| {
            let [a, c, d] = bits(b.min);
            let [e, f, g] = bits(b.max);
            let [h, i, j] = bits(b.color);
            [a, c, d, e, f, g, h, i, j]
        })
        .collect();
    (spheres, boxes, scene.warnings.clone())
}

/// The outcome of reading `text`: its contents, or its error message.
fn read(text: &str) -> Result<Contents, String> {
    Scene::parse("scene.toml", text)
        .map(|s| contents(&s))
        .map_err(|e| e.to_string())
}

/// An outcome with each message cut to its lines that start `error:` or `warning:`.
fn headlines(outcome: &Result<Contents, String>) -> Result<Contents, String> {
    let cut = |m: &str| {
        m.lines()
            .filter(|l| l.starts_with("error") || l.starts_with("warning"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    match outcome {
        Ok((s, b, w)) => Ok((s.clone(), b.clone(), w.iter().map(|m| cut(m)).collect())),
        Err(e) => Err(cut(e)),
    }
}

#[test]
fn every_way_of_reading_a_scene_gives_the_same_objects_and_messages() {
    let (mut ok, mut failed, mut warned) = (0, 0, 0);
    for seed in 1..=300u64 {
        let n = 1 + (seed as usize * 7) % 40;
        for crlf in [false, true] {
            let text = |form| scene(seed, n, form, crlf, false);
            let tables = read(&text(Form::Tables));
            let whole = read(&text(Form::Whole));
            let commas = read(&text(Form::Commas));
            let inline = read(&text(Form::Inline));
            // The same lines, columns and indices, read three ways: the same bytes.
            assert_eq!(
                tables, whole,
                "seed {seed}, crlf {crlf}: direct against whole"
            );
            // The commas change the quoted lines, not the message lines.
            assert_eq!(
                headlines(&tables),
                headlines(&commas),
                "seed {seed}, crlf {crlf}: direct against alone"
            );
            // Written otherwise: the same objects, and a failure where the other fails.
            match (&tables, &inline) {
                (Ok(a), Ok(b)) => {
                    assert_eq!((&a.0, &a.1), (&b.0, &b.1), "seed {seed}: objects");
                    assert_eq!(a.2.len(), b.2.len(), "seed {seed}: warnings");
                    ok += 1;
                    warned += usize::from(!a.2.is_empty());
                }
                (Err(e), Err(_)) => {
                    if std::env::var_os("SHOW").is_some() {
                        eprintln!("{}", e.lines().next().unwrap());
                    }
                    failed += 1
                }
                _ => panic!("seed {seed}: tables {tables:?}\ninline {inline:?}"),
            }
        }
    }
    // Both outcomes, and warnings, are exercised.
    assert!(
        ok > 100 && failed > 100 && warned > 50,
        "{ok} read, {failed} refused, {warned} warned"
    );
}

/// A syntax error (a key given twice, `1e400`) stops the checks of its own part of the
/// file only: the object table it is in, or the text outside the object tables. The
/// other parts are read on their own, so their errors are certain and are reported too.
#[test]
fn a_syntax_error_stops_only_its_own_table() {
    let mut refused = 0;
    for seed in 1..=200u64 {
        let n = 1 + (seed as usize * 7) % 40;
        let text = |form| scene(seed, n, form, false, true);
        let tables = read(&text(Form::Tables));
        let commas = read(&text(Form::Commas));
        let inline = read(&text(Form::Inline));
        assert_eq!(headlines(&tables), headlines(&commas), "seed {seed}");
        assert_eq!(tables.is_ok(), inline.is_ok(), "seed {seed}");
        refused += usize::from(tables.is_err());
    }
    assert!(refused > 50, "{refused}");
    let text = "[camera]\neye = [0, 0, 5]\n\
        [[sphere]]\ncenter = [0, 0, 0]\nradius = 1\nradius = 2\n\
        [[sphere]]\ncenter = [0, 0, 0]\nradius = -1\n";
    let e = Scene::parse("s.toml", text).unwrap_err().to_string();
    assert!(e.contains("s.toml:6:1: duplicate key"), "{e}");
    assert!(
        e.contains("s.toml:9:10: sphere[1].radius must be > 0"),
        "{e}"
    );
    // In the rest of the file, the same: a later table's error is still reported.
    let text = text
        .replace("radius = 2\n", "")
        .replace("eye = [0, 0, 5]", "eye == [0, 0, 5]]");
    let e = Scene::parse("s.toml", &text).unwrap_err().to_string();
    assert!(e.contains("s.toml:2:"), "{e}");
    assert!(
        e.contains("s.toml:8:10: sphere[1].radius must be > 0"),
        "{e}"
    );
}

#[test]
fn an_error_after_tables_read_directly_names_its_line_column_and_index() {
    let mut text = String::from("[camera]\neye = [0, 0, 5]\n");
    for k in 0..1000 {
        writeln!(text, "[[sphere]]\ncenter = [{k}, 0, 0]\nradius = 0.5").unwrap();
    }
    text.push_str("[[box]]\nmin = [0, 0, 0]\nmax = [1, 1, 1]\n");
    text.push_str("[[sphere]]\ncenter = [0, 0, 0]\nradius = -2 # wrong\n");
    text.push_str("[[box]]\nmin = [0, 0, 0]\nmax = [1, 1, -1]\n");
    let e = Scene::parse("big.toml", &text).unwrap_err().to_string();
    assert!(
        e.contains("error: big.toml:3008:10: sphere[1000].radius must be > 0, found -2"),
        "{e}"
    );
    assert!(e.contains("error: big.toml:3010:7: box[1].min[2]"), "{e}");
    assert!(e.contains("big.toml has 2 errors"), "{e}");
    // The camera's own errors, in the rest of the file, keep their lines too.
    let text = text.replace("eye = [0, 0, 5]", "eye = [0, 0]");
    let e = Scene::parse("big.toml", &text).unwrap_err().to_string();
    assert!(e.contains("error: big.toml:2:7: camera.eye"), "{e}");
    assert!(e.contains("big.toml has 3 errors"), "{e}");
}

#[test]
fn a_file_is_read_as_its_text_is() {
    let dir = tempfile::tempdir().unwrap();
    for seed in [3u64, 17, 40] {
        let text = scene(seed, 25, Form::Tables, seed == 17, false);
        // A byte-order mark, as some Windows editors write, is not text.
        let bytes = [&[0xEF, 0xBB, 0xBF][..], text.as_bytes()].concat();
        let path = dir.path().join(format!("s{seed}.toml"));
        std::fs::write(&path, &bytes).unwrap();
        let from_file = Scene::load(Some(&path)).map(|s| contents(&s));
        let from_text = Scene::parse(&path.display().to_string(), &text).map(|s| contents(&s));
        assert_eq!(
            from_file.map_err(|e| e.to_string()),
            from_text.map_err(|e| e.to_string()),
            "seed {seed}"
        );
    }
}

/// A scene of a few MB is read by several threads (the tables in batches of 1 MiB, put
/// back in file order): the same objects, messages and warnings as one document.
#[test]
fn a_large_scene_read_in_parallel_is_read_as_one_document() {
    // With mistakes: the first 20 errors, their count, byte for byte.
    let tables = read(&scene(7, 30_000, Form::Tables, false, false));
    let whole = read(&scene(7, 30_000, Form::Whole, false, false));
    let e = tables.as_ref().unwrap_err();
    assert!(e.contains("errors; the first 20 are shown"), "{e}");
    assert_eq!(tables, whole);
    // Without: every object, bit for bit, and the first five warnings.
    let mut rng = Rng(11);
    let mut text = String::from("[camera]\neye = [0, 0, 90]\n");
    let mut inline = String::from("sphere = [\n");
    for k in 0..40_000 {
        let c = [0; 3].map(|_| 100.0 * rng.unit() - 50.0);
        let r = 0.01 + rng.unit();
        let color = if k % 7000 == 3 { 2.0 } else { rng.unit() };
        let (c, r) = if k % 2 == 0 {
            (
                format!("[{:?}, {:?}, {:?}]", c[0], c[1], c[2]),
                format!("{r:?}"),
            )
        } else {
            (
                format!("[{:e}, {:.5}, {}]", c[0], c[1], c[2] as i64),
                format!("{r:e}"),
            )
        };
        writeln!(
            text,
            "[[sphere]]\ncenter = {c}\nradius = {r}\ncolor = [{color}, 0, 0]"
        )
        .unwrap();
        writeln!(
            inline,
            "{{ center = {c}, radius = {r}, color = [{color}, 0, 0] }},"
        )
        .unwrap();
    }
    inline.push_str("]\n[camera]\neye = [0, 0, 90]\n");
    assert!(text.len() > 4 << 20, "{}", text.len());
    let tables = read(&text).unwrap();
    let inline = read(&inline).unwrap();
    assert_eq!((&tables.0, &tables.1), (&inline.0, &inline.1));
    assert_eq!(tables.0.len(), 40_000);
    assert_eq!(tables.2.len(), 6, "{:?}", tables.2);
    assert!(tables.2[0].contains("sphere[3].color"), "{}", tables.2[0]);
    assert!(
        tables.2[4].contains("sphere[28003].color"),
        "{}",
        tables.2[4]
    );
    assert!(
        tables.2[5].contains("1 more colours above 1"),
        "{}",
        tables.2[5]
    );
}

/// The placed objects of a scene as bits (shape, matrix, colour), and its warnings.
fn placed_contents(text: &str) -> Result<(Vec<String>, Vec<String>), String> {
    Scene::parse("scene.toml", text)
        .map(|s| {
            let placed = s
                .placed
                .iter()
                .map(|p| {
                    let m: Vec<u64> = p
                        .matrix
                        .to_cols_array()
                        .iter()
                        .map(|x| x.to_bits())
                        .collect();
                    let c: Vec<u64> = p.color.to_array().iter().map(|x| x.to_bits()).collect();
                    format!("{:?} {m:?} {c:?}", p.shape)
                })
                .collect();
            (placed, s.warnings.clone())
        })
        .map_err(|e| e.to_string())
}

/// Cylinders and cones are read a table at a time, each checked alone, as transformed
/// spheres and boxes are: a file of many is never held as one document (876 267
/// cylinders in 60 MB took 2.75 GB that way). The objects, their order and every message
/// are those of the whole document, bit for bit and byte for byte, errors at their line,
/// column and index (`cylinder[k]` counts the cylinders before it).
#[test]
fn cylinders_and_cones_read_a_table_at_a_time_are_the_whole_documents() {
    let mut refused = 0;
    for seed in 1..=60u64 {
        let mut rng = Rng(seed);
        let mut text = String::from("[camera]\neye = [0, 1, 60]\nresolution = [8, 6]\n");
        let n = 5 + (seed as usize * 13) % 300;
        // Every fourth scene writes its numbers in all of TOML's forms, some out of range.
        let varied = seed % 4 == 0;
        let num = |rng: &mut Rng, lo: f64, hi: f64| {
            if varied {
                number(rng, lo, hi, false)
            } else {
                format!("{:?}", lo + (hi - lo) * rng.unit())
            }
        };
        for k in 0..n {
            let c = format!(
                "[{}, {}, {}]",
                num(&mut rng, -40.0, 40.0),
                num(&mut rng, -40.0, 40.0),
                num(&mut rng, -40.0, 0.0)
            );
            match rng.below(6) {
                0 => writeln!(text, "[[sphere]]\ncenter = {c}\nradius = 0.5").unwrap(),
                1 => writeln!(
                    text,
                    "[[box]]\nmin = [-1, -1, -1]\nmax = [1, 1, 1]\ntransform = {{ scale = [0.5, 1, 2], translate = {c} }}"
                )
                .unwrap(),
                2 | 3 => {
                    let radius = if rng.below(4 * n as u64) == 0 { "-1".to_string() } else { num(&mut rng, 0.1, 3.0) };
                    writeln!(text, "[[cylinder]]   # {k}\ncenter = {c}\nradius = {radius}\nheight = 2").unwrap();
                    if rng.below(3) == 0 {
                        writeln!(text, "parts = [\"sides\", \"top\"]").unwrap();
                    }
                    if rng.below(3) == 0 {
                        writeln!(text, "transform = {{ rotate = {{ axis = [1, 1, 0], angle = 30 }} }}").unwrap();
                    }
                }
                _ => {
                    let parts = if rng.below(4 * n as u64) == 0 { "[\"top\"]" } else { "[\"bottom\"]" };
                    writeln!(text, "[[cone]]\ncenter = {c}\nbottom_radius = 1.5\nparts = {parts}\ncolor = [0.2, 0.9, 0.4]").unwrap();
                }
            }
        }
        let streamed = placed_contents(&text);
        let whole = placed_contents(&format!(
            "{text}[slab2d]\n[[slab2d.ray]]\norigin = [0, 0]\ndir = [1, 1]\nlabel = \"\"\"diag\"\"\"\n"
        ));
        assert_eq!(streamed, whole, "seed {seed}");
        refused += usize::from(streamed.is_err());
    }
    // Both outcomes are exercised.
    assert!((5..55).contains(&refused), "{refused} of 60 refused");
}

/// A sub-table of an object, `[cylinder.transform]` after its `[[cylinder]]`, belongs to
/// that table in TOML, and is read with it; a header that names an object kind in any
/// other form (`[ cone.transform ]`, `["sphere"]`, `[box]`) sends the file to the whole
/// document, the one reader that knows where it belongs. Either way the objects and the
/// messages are the whole document's.
#[test]
fn sub_tables_of_objects_are_read_with_their_table() {
    let cases = [
        "[[cylinder]]\n[cylinder.transform]\nscale = [2, 1, 1]\n[[cylinder]]\n[cylinder.transform]\nscale = [1, 2, 1]\n",
        "[[cone]]\nheight = 1\n[cone.transform.rotate]\naxis = [0, 0, 1]\nangle = 30\n[[ cone ]]\n",
        "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n[sphere.transform]\nscale = [1, 2, 3]\n[camera]\neye = [0, 0, 9]\n",
        "[[box]]\nmin = [0, 0, 0]\nmax = [1, 1, 1]\n[box.transform]\ntranslate = [0, 0, -3]\n[[box]]\nmin = [0, 0, 0]\nmax = [1, 2, 1]\n",
        "[[cone]]\n[ cone.transform ]\nscale = [1, 2, 1]\n",
        "[[cylinder]]\n[\"cylinder\".transform]\nscale = [1, 2, 1]\n",
        "[[cylinder]]\nradius = 0.5\n[cylinder]\nradius = 1\n",
        "[[cylinder]]\nradius = 0.5\n[cylinder.transform]\nscale = [2, 1, 1]\n[camera]\nfov_y = = 3\n",
        "[[cylinder]]\n[[cylinder.parts]]\n",
    ];
    let mut read_ok = 0;
    for text in cases {
        let streamed = placed_contents(text);
        let whole = placed_contents(&format!(
            "{text}[slab2d]\n[[slab2d.ray]]\norigin = [0, 0]\ndir = [1, 1]\nlabel = \"\"\"diag\"\"\"\n"
        ));
        assert_eq!(streamed, whole, "{text}");
        read_ok += usize::from(streamed.is_ok());
    }
    assert_eq!(
        read_ok, 6,
        "the first six are scenes, the last three are refused"
    );
}

/// Run `tracer --scene /dev/stdin` with `text` piped in, and `args`.
#[cfg(unix)]
fn piped(text: &[u8], args: &[&str]) -> std::process::Output {
    use std::io::Write as _;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_tracer"))
        .args(["--scene", "/dev/stdin"])
        .args(args)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let owned = text.to_vec();
    // Written from a thread: the tracer may stop reading early (an error), and a pipe's
    // buffer is smaller than the text.
    let writer = std::thread::spawn(move || {
        let _ = stdin.write_all(&owned);
    });
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap();
    out
}

/// A scene through a pipe, which cannot be opened and read again, is the same scene as
/// in a file, whichever way it is read: a table at a time, as one document (a multi-line
/// string, a header in another form), or as Open Inventor. A pipe over the cap of a
/// document read whole that needs reading whole is refused, not read as empty.
#[cfg(unix)]
#[test]
fn a_piped_scene_is_the_files_scene() {
    let dir = tempfile::tempdir().unwrap();
    let lab = std::fs::read(common::repo("scenes/iv/lab_final.iv")).unwrap();
    let cases: Vec<Vec<u8>> = vec![
        b"[camera]\nresolution = [4, 3]\n[[cone]]\n[[ cone ]]\n".to_vec(),
        b"[camera]\nresolution = [4, 3]\n[slab2d]\n[[slab2d.ray]]\norigin = [0, 0]\ndir = [1, 1]\nlabel = \"\"\"x\"\"\"\n[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n".to_vec(),
        b"[[cylinder]]\n[cylinder.transform]\nscale = [2, 1, 1]\n[camera]\nresolution = [4, 3]\n".to_vec(),
        lab,
    ];
    for (k, text) in cases.iter().enumerate() {
        let path = dir.path().join(format!("case{k}"));
        std::fs::write(&path, text).unwrap();
        let args = ["--pixel", "1,1", "--json", "--size", "4x3"];
        let from_file = std::process::Command::new(env!("CARGO_BIN_EXE_tracer"))
            .args(["--scene", path.to_str().unwrap()])
            .args(args)
            .output()
            .unwrap();
        let from_pipe = piped(text, &args);
        assert!(
            from_file.status.success(),
            "case {k}: {}",
            common::stderr(&from_file)
        );
        assert!(
            from_pipe.status.success(),
            "case {k}: {}",
            common::stderr(&from_pipe)
        );
        let objects = |o: &std::process::Output| {
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            v["objects"].as_array().unwrap().len()
        };
        assert!(objects(&from_file) > 0, "case {k}");
        assert_eq!(from_file.stdout, from_pipe.stdout, "case {k}");
    }
    // Over 64 MiB of sphere tables, read a table at a time, then a header only the whole
    // document can place.
    let table = "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n";
    let mut big = table.repeat((64 << 20) / table.len() + 1).into_bytes();
    big.extend_from_slice(b"[[cone]]\n[ cone.transform ]\nscale = [1, 2, 1]\n");
    let o = piped(&big, &["--stage", "camera", "--out", "out"]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    assert!(
        common::stderr(&o).contains("a scene file may be at most"),
        "{}",
        common::stderr(&o)
    );
}
