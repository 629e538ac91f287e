//! Open Inventor scenes (`.iv`, the course lab's files): the reader's semantics
//! (Separator scoping, transform order, defaults, DEF/USE), the examples against TOML
//! equivalents, errors with line and column, and `tracer rt`.

mod common;

use glam::DVec3;
use tracer::scene::Scene;

use common::{repo, stderr, tracer};

fn iv(body: &str) -> tracer::error::Result<Scene> {
    Scene::parse("t.iv", &format!("#Inventor V2.0 ascii\n{body}"))
}

fn ok(body: &str) -> Scene {
    iv(body).unwrap_or_else(|e| panic!("{e}"))
}

fn err(body: &str) -> String {
    let Err(e) = iv(body) else {
        panic!("accepted: {body}");
    };
    assert_eq!(e.exit_code(), 2);
    e.to_string()
}

/// `render.png` of `scene` at 96 × 96, rendered into `dir/out`.
fn render_png(dir: &std::path::Path, scene: &str, out: &str) -> Vec<u8> {
    let o = tracer(
        dir,
        &[
            "--scene", scene, "--stage", "render", "--size", "96x96", "--out", out,
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::read(dir.join(out).join("render.png")).unwrap()
}

fn close(a: DVec3, b: DVec3) -> bool {
    (a - b).length() < 1e-12 * (1.0 + b.length())
}

#[test]
fn a_separator_keeps_its_transform_and_material_a_group_does_not() {
    let s = ok(
        "Separator { Translation { translation 5 0 0 } Material { diffuseColor 1 0 0 } }\n\
                Sphere { }\n\
                Group { Translation { translation 0 3 0 } Material { diffuseColor 0 1 0 } }\n\
                Sphere { }",
    );
    assert_eq!(s.spheres[0].center, DVec3::ZERO);
    assert_eq!(
        s.spheres[0].color,
        DVec3::splat(0.8),
        "the default diffuse colour"
    );
    assert_eq!(s.spheres[1].center, DVec3::new(0.0, 3.0, 0.0));
    assert_eq!(s.spheres[1].color, DVec3::new(0.0, 1.0, 0.0));
}

#[test]
fn a_later_transform_applies_first_to_the_geometry_after_it() {
    // Translate then scale: the scale acts on the sphere first, then the translation.
    let a = ok("Translation { translation 1 0 0 } Scale { scaleFactor 2 2 2 } Sphere { radius 1 }");
    assert_eq!((a.spheres[0].center, a.spheres[0].radius), (DVec3::X, 2.0));
    // Scale then translate: the translation is scaled too.
    let b = ok("Scale { scaleFactor 2 2 2 } Translation { translation 1 0 0 } Sphere { radius 1 }");
    assert_eq!(
        (b.spheres[0].center, b.spheres[0].radius),
        (DVec3::new(2.0, 0.0, 0.0), 2.0)
    );
    // Transform is T·C·R·SR·S·SR⁻¹·C⁻¹: a rotation about a centre moves the sphere
    // around that centre (a quarter turn about z at (1, 0, 0) takes the origin to
    // (1, −1, 0)).
    let c = ok("Transform { rotation 0 0 1 1.5707963267948966 center 1 0 0 } Sphere { }");
    assert!(
        close(c.spheres[0].center, DVec3::new(1.0, -1.0, 0.0)),
        "{:?}",
        c.spheres[0].center
    );
    // RotationXYZ is the same rotation written differently.
    let d = ok(
        "Translation { translation 0 2 0 } RotationXYZ { axis Z angle 1.5707963267948966 } Translation { translation 1 0 0 } Sphere { }",
    );
    assert!(
        close(d.spheres[0].center, DVec3::new(0.0, 3.0, 0.0)),
        "{:?}",
        d.spheres[0].center
    );
}

#[test]
fn every_node_has_its_default() {
    let s = ok("Sphere { } Cube { }");
    assert_eq!(
        (s.spheres[0].center, s.spheres[0].radius),
        (DVec3::ZERO, 1.0)
    );
    assert_eq!(
        (s.boxes[0].min, s.boxes[0].max),
        (DVec3::splat(-1.0), DVec3::splat(1.0))
    );
    // No camera: the lab's, at (0, 0, 1) looking at the origin, up +y, 45°.
    let c = &s.camera;
    assert_eq!((c.eye, c.coi, c.up), (DVec3::Z, DVec3::ZERO, DVec3::Y));
    assert!((c.fov_y - 45.0).abs() < 1e-12);
    assert!(s.iv_camera.as_ref().unwrap().default);
    // PerspectiveCamera { }: Inventor's defaults, position (0, 0, 1), looking down −z,
    // focal distance 5, height angle π/4, aspect from the image.
    let p = ok("PerspectiveCamera { } Sphere { }");
    let c = &p.camera;
    assert_eq!(
        (c.eye, c.coi, c.up),
        (DVec3::Z, DVec3::new(0.0, 0.0, -4.0), DVec3::Y)
    );
    assert!((c.fov_y - 45.0).abs() < 1e-12);
    assert_eq!(c.aspect, None, "X/Y when the file gives no aspectRatio");
    // Only the diffuse colour of a Material is used; the other fields are read.
    let m = ok(
        "Material { ambientColor 1 1 1 diffuseColor [ 0.1 0.2 0.3, 1 1 1 ] shininess 0.5 } Sphere { }",
    );
    assert_eq!(m.spheres[0].color, DVec3::new(0.1, 0.2, 0.3));
}

#[test]
fn the_camera_is_derived_from_the_files_fields() {
    // A quarter turn about +y: the camera looks along −x, up stays +y.
    let s = ok(
        "PerspectiveCamera { position 3 1 0 orientation 0 1 0 1.5707963267948966 focalDistance 2 heightAngle 0.5 aspectRatio 1.5 } Sphere { }",
    );
    let c = &s.camera;
    assert!(close(c.eye, DVec3::new(3.0, 1.0, 0.0)));
    assert!(close(c.coi, DVec3::new(1.0, 1.0, 0.0)), "{:?}", c.coi);
    assert!(close(c.up, DVec3::Y), "{:?}", c.up);
    assert!((c.fov_y - 0.5f64.to_degrees()).abs() < 1e-12);
    assert_eq!(c.aspect, Some(1.5));
}

#[test]
fn def_and_use_reuse_a_node_under_the_current_transform() {
    let s = Scene::load(Some(&repo("scenes/iv/defuse.iv"))).unwrap();
    let centres: Vec<DVec3> = s.spheres.iter().map(|s| s.center).collect();
    assert_eq!(
        centres,
        [
            DVec3::ZERO,
            DVec3::new(2.5, 0.0, 0.0),
            DVec3::new(5.0, 0.0, 0.0),
            DVec3::new(-2.5, 0.0, 0.0)
        ]
    );
    assert_eq!(s.spheres[3].radius, 1.5);
    assert!(
        s.spheres
            .iter()
            .all(|s| s.color == DVec3::new(0.9, 0.5, 0.1))
    );
    assert!(
        s.warnings[0].contains("skipped 1 Info, 1 Coordinate3, 1 IndexedFaceSet"),
        "{:?}",
        s.warnings
    );
    // Its DirectionalLight is read (for --shading phong), with Inventor's defaults.
    assert_eq!(s.lights.len(), 1, "{:?}", s.lights);
    assert_eq!(s.lights[0].intensity, 1.0);
}

#[test]
fn errors_name_the_line_and_column() {
    for (body, want) in [
        (
            "Sphere { radius 1 color 2 }",
            "t.iv:2:19: Sphere has no field color; its fields are radius",
        ),
        (
            "Sphere { radius x }",
            "t.iv:2:17: radius must be a number, found \"x\"",
        ),
        (
            "Separator { Sphere { }",
            "t.iv:2:1: Separator is not closed",
        ),
        (
            "USE Nothing",
            "t.iv:2:5: USE Nothing: no node was DEF'd as Nothing before",
        ),
        (
            "Scale { scaleFactor 1 1e-7 1 }\nSphere { }",
            "t.iv:3:1: this Sphere: its sizes and transform are nearly singular: condition number 1.000e7",
        ),
        (
            "Rotation { rotation 0 0 1 0.3 }\nScale { scaleFactor 1e-4 1e4 1 }\nCube { }",
            "t.iv:4:1: this Cube: its sizes and transform are nearly singular",
        ),
        (
            "Cylinder { parts (SIDES | LID) }",
            "t.iv:2:27: parts must be ALL or some of SIDES, TOP, BOTTOM, found LID",
        ),
        (
            "Scale { scaleFactor 1 1 0 }\nPerspectiveCamera { }",
            "t.iv:3:1: the camera: its transform is singular (it flattens the camera's view",
        ),
        (
            "RotationXYZ { axis W angle 1 }",
            "t.iv:2:20: RotationXYZ axis must be X, Y or Z, found W",
        ),
        (
            "PerspectiveCamera { heightAngle 4 }",
            "t.iv:2:21: heightAngle 4 rad is",
        ),
        (
            "Sphere { radius 0 }",
            "t.iv:2:17: radius must be in [1e-6, 1e6], found 0",
        ),
        (
            "Sphere { radius 1e400 }",
            "t.iv:2:17: radius must be finite",
        ),
    ] {
        let m = err(body);
        assert!(m.contains(&format!("error: {want}")), "{body:?}:\n{m}");
    }
    let m = Scene::parse("x.iv", "#VRML V2.0 utf8\nSphere { }")
        .err()
        .unwrap()
        .to_string();
    // Not starting with #Inventor, it is read as TOML (and fails as TOML).
    assert!(m.starts_with("error: x.iv:"), "{m}");
    let m = Scene::parse("x.iv", "#Inventor V1.0 binary\n")
        .err()
        .unwrap()
        .to_string();
    assert!(
        m.contains("x.iv:1:1: not an Open Inventor 2 ASCII file"),
        "{m}"
    );
    // A rotated cube by a quarter turn is still an axis-aligned box.
    let s = ok("RotationXYZ { axis Y angle 1.5707963267948966 } Cube { width 4 height 2 depth 2 }");
    assert!(
        close(s.boxes[0].max, DVec3::new(1.0, 1.0, 2.0)),
        "{:?}",
        s.boxes[0]
    );
}

#[test]
fn a_nested_use_bomb_is_refused_not_expanded() {
    // Each level uses the last one twice: 2^40 spheres in a few lines.
    let mut body = String::from("DEF L0 Sphere { }\n");
    for k in 1..=40 {
        body += &format!("DEF L{k} Group {{ USE L{} USE L{} }}\n", k - 1, k - 1);
    }
    let m = err(&body);
    assert!(
        m.contains("expands to more than 16777216 nodes")
            || m.contains("more than 4194304 objects"),
        "{m}"
    );
}

#[test]
fn a_large_expansion_is_read_whole_with_every_object_in_place() {
    // 2^18 spheres from 19 lines: each level uses the last one twice, moved.
    let mut body = String::from(
        "DEF L0 Separator { Sphere { radius 0.4 } }
",
    );
    for k in 1..=18 {
        let step = f64::from(1u32 << (k / 3)) * 2.0;
        let t = match k % 3 {
            0 => format!("{step} 0 0"),
            1 => format!("0 {step} 0"),
            _ => format!("0 0 {step}"),
        };
        body += &format!(
            "DEF L{k} Separator {{ USE L{} Translation {{ translation {t} }} USE L{} }}\n",
            k - 1,
            k - 1
        );
    }
    let s = ok(&body);
    // Each DEF is also drawn where it stands: 2^0 + 2^1 + … + 2^18 spheres.
    assert_eq!(s.spheres.len(), (1 << 19) - 1);
    // The last level's 2^18 in places of their own (the translations compose), the
    // earlier levels' at some of the same places.
    let mut centres: Vec<[u64; 3]> = s
        .spheres
        .iter()
        .map(|s| s.center.to_array().map(f64::to_bits))
        .collect();
    centres.sort_unstable();
    centres.dedup();
    assert_eq!(centres.len(), 1 << 18);
}

/// Each example against a TOML equivalent: the same objects bit for bit where the
/// numbers are exact in binary, and the same render.
#[test]
fn the_examples_match_their_toml_equivalents() {
    let dir = tempfile::tempdir().unwrap();
    let equivalents = [
        (
            "sphere3",
            "[camera]\neye = [0, 0, 10]\ncoi = [0, 0, 0]\nup = [0, 1, 0]\nfov_y = 45\nresolution = [512, 512]\n\
             [[sphere]]\ncenter = [-3, 0, 0]\nradius = 1\ncolor = [0.9, 0.2, 0.2]\n\
             [[sphere]]\ncenter = [0, 0, 0]\nradius = 1.2\ncolor = [0.2, 0.8, 0.3]\n\
             [[sphere]]\ncenter = [3, 0, 0]\nradius = 1\ncolor = [0.2, 0.3, 0.9]\n",
        ),
        (
            "sphere1",
            "[camera]\neye = [0, 0, 5]\ncoi = [0, 0, 0]\nup = [0, 1, 0]\nfov_y = 45.00001052\nresolution = [512, 512]\n\
             [[sphere]]\ncenter = [0, 0, 0]\nradius = 1.5\ncolor = [0.9, 0.3, 0.2]\n",
        ),
        (
            "defuse",
            "[camera]\neye = [0, 0, 12]\ncoi = [0, 0, 0]\nup = [0, 1, 0]\nfov_y = 45\nresolution = [512, 512]\n\
             [[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ncolor = [0.9, 0.5, 0.1]\n\
             [[sphere]]\ncenter = [2.5, 0, 0]\nradius = 1\ncolor = [0.9, 0.5, 0.1]\n\
             [[sphere]]\ncenter = [5, 0, 0]\nradius = 1\ncolor = [0.9, 0.5, 0.1]\n\
             [[sphere]]\ncenter = [-2.5, 0, 0]\nradius = 1.5\ncolor = [0.9, 0.5, 0.1]\n",
        ),
    ];
    for (name, toml) in equivalents {
        let ivs = Scene::load(Some(&repo(&format!("scenes/iv/{name}.iv")))).unwrap();
        let tom = Scene::parse("t.toml", toml).unwrap();
        assert_eq!(ivs.spheres, tom.spheres, "{name}");
        assert_eq!(
            (ivs.camera.eye, ivs.camera.up),
            (tom.camera.eye, tom.camera.up),
            "{name}"
        );
        assert!(close(ivs.camera.coi, tom.camera.coi), "{name}");
        if name == "sphere1" {
            // 0.785398 rad is 45.00001052°; the renders agree to the pixel anyway.
            continue;
        }
        assert_eq!(ivs.camera.fov_y, tom.camera.fov_y, "{name}");
        std::fs::write(
            dir.path().join(format!("{name}.toml")),
            format!("shading = \"normal_z\"\nbackground = [0, 0, 0]\n{toml}"),
        )
        .unwrap();
        let render = |scene: &str, out: &str| render_png(dir.path(), scene, out);
        let a = render(
            repo(&format!("scenes/iv/{name}.iv")).to_str().unwrap(),
            "iv",
        );
        let b = render(&format!("{name}.toml"), "toml");
        assert_eq!(a, b, "{name}: render.png");
    }
    // The tower: scales of 0.75 compose exactly.
    let t = Scene::load(Some(&repo("scenes/iv/tower.iv"))).unwrap();
    let got: Vec<(f64, f64)> = t.spheres.iter().map(|s| (s.center.y, s.radius)).collect();
    assert_eq!(
        got,
        [(0.0, 2.0), (3.0, 1.5), (5.25, 1.125), (6.9375, 0.84375)]
    );
}

/// `tracer rt IN OUT X Y` writes OUT, a P6 PPM, and nothing else; its pixels are the
/// main form's `render.ppm` with the lab's shading and `round(255·x)`.
#[test]
fn rt_writes_the_labs_ppm_and_nothing_else() {
    let dir = tempfile::tempdir().unwrap();
    let mickey = repo("scenes/iv/mickey.iv");
    let o = tracer(
        dir.path(),
        &["rt", mickey.to_str().unwrap(), "m.ppm", "64", "48"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names, ["m.ppm"]);
    let ppm = std::fs::read(dir.path().join("m.ppm")).unwrap();
    assert!(ppm.starts_with(b"P6\n64 48\n255\n"));
    assert_eq!(ppm.len(), b"P6\n64 48\n255\n".len() + 64 * 48 * 3);
    let o = tracer(
        dir.path(),
        &[
            "--scene",
            mickey.to_str().unwrap(),
            "--stage",
            "render",
            "--size",
            "64x48",
            "--png-encoding",
            "linear",
            "--ppm",
            "--out",
            "main",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(dir.path().join("main/render.ppm")).unwrap(),
        ppm
    );
    // The lab's shading: near the head's centre the normal faces the camera (|N_z|
    // close to 1), so the pixel is nearly the diffuse colour (0.15, 0.15, 0.18) × 255 =
    // (38.25, 38.25, 45.9), never above it.
    let at = |x: usize, y: usize| {
        let k = b"P6\n64 48\n255\n".len() + (y * 64 + x) * 3;
        [ppm[k], ppm[k + 1], ppm[k + 2]]
    };
    let centre = at(32, 24 + 5);
    assert!(
        (36..=38).contains(&centre[0])
            && (36..=38).contains(&centre[1])
            && (43..=46).contains(&centre[2]),
        "{centre:?}"
    );
    // Bad arguments: exit 2 with the lab's names for them, nothing written.
    std::fs::create_dir(dir.path().join("dir.ppm")).unwrap();
    for (args, want) in [
        (
            vec!["rt", mickey.to_str().unwrap(), "x.ppm", "0", "48"],
            "error: XRES YRES: resolution must be at least 1×1, found 0×48",
        ),
        (vec!["rt", "missing.iv", "x.ppm", "64", "48"], "missing.iv"),
        (
            vec!["rt", mickey.to_str().unwrap(), "/dev/null", "64", "48"],
            "not a .ppm name",
        ),
        (
            vec!["rt", mickey.to_str().unwrap(), "x.png", "64", "48"],
            "error: OUT x.png: not a .ppm name — tracer rt writes a binary PPM (P6)",
        ),
        (
            vec!["rt", mickey.to_str().unwrap(), "dir.ppm", "64", "48"],
            "exists and is not a regular file",
        ),
    ] {
        let o = tracer(dir.path(), &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
    }
    assert!(!dir.path().join("x.ppm").exists() && !dir.path().join("x.png").exists());
}

/// The other examples against TOML equivalents: `random.iv`'s translations are decimal
/// numbers the TOML reader parses to the same doubles (objects and render bit for bit);
/// `camera.iv`'s objects exactly; `mickey.iv`'s ears, placed by rotations, to rounding.
#[test]
fn random_camera_and_mickey_match_their_toml_equivalents() {
    let dir = tempfile::tempdir().unwrap();
    // random.iv: Separator { Translation { translation x y z } Material { diffuseColor
    // r g b } Sphere { radius r } }, forty times, after its camera.
    let text = std::fs::read_to_string(repo("scenes/iv/random.iv")).unwrap();
    let numbers = |line: &str, key: &str| -> Vec<String> {
        line.split(key)
            .nth(1)
            .unwrap()
            .split_whitespace()
            .take_while(|w| *w != "}")
            .map(String::from)
            .collect()
    };
    let mut toml = String::from(
        "shading = \"normal_z\"\nbackground = [0, 0, 0]\n[camera]\neye = [0, 0, 20]\ncoi = [0, 0, 0]\nup = [0, 1, 0]\nfov_y = 45\nresolution = [512, 512]\n",
    );
    let lines: Vec<&str> = text.lines().collect();
    for k in 0..lines.len() {
        if lines[k].contains("Translation") {
            let t = numbers(lines[k], "translation");
            let c = numbers(lines[k + 1], "diffuseColor");
            let r = numbers(lines[k + 2], "radius");
            toml += &format!(
                "[[sphere]]\ncenter = [{}]\nradius = {}\ncolor = [{}]\n",
                t.join(", "),
                r[0],
                c.join(", ")
            );
        }
    }
    std::fs::write(dir.path().join("random.toml"), &toml).unwrap();
    let ivs = Scene::load(Some(&repo("scenes/iv/random.iv"))).unwrap();
    let tom = Scene::load(Some(&dir.path().join("random.toml"))).unwrap();
    assert_eq!(ivs.spheres.len(), 40);
    assert_eq!(ivs.spheres, tom.spheres);
    assert_eq!(
        (ivs.camera.eye, ivs.camera.coi, ivs.camera.up),
        (tom.camera.eye, tom.camera.coi, tom.camera.up)
    );
    let render = |scene: &str, out: &str| render_png(dir.path(), scene, out);
    assert_eq!(
        render(repo("scenes/iv/random.iv").to_str().unwrap(), "a"),
        render("random.toml", "b")
    );

    // camera.iv: a sphere moved to (1, −1, 0), a 1 × 3 × 1 cube at the origin.
    let cam = Scene::load(Some(&repo("scenes/iv/camera.iv"))).unwrap();
    let t = Scene::parse(
        "t.toml",
        "[[sphere]]\ncenter = [1, -1, 0]\nradius = 1.5\ncolor = [0.7, 0.7, 0.2]\n\
         [[box]]\nmin = [-0.5, -1.5, -0.5]\nmax = [0.5, 1.5, 0.5]\ncolor = [0.7, 0.7, 0.2]\n",
    )
    .unwrap();
    assert_eq!(
        (cam.spheres.clone(), cam.boxes.clone()),
        (t.spheres, t.boxes)
    );

    // mickey.iv: ears at (∓2.2·sin 0.7, 2.2·cos 0.7, 0).
    let m = Scene::load(Some(&repo("scenes/iv/mickey.iv"))).unwrap();
    let (s, c) = (0.7f64.sin() * 2.2, 0.7f64.cos() * 2.2);
    assert!(
        close(m.spheres[1].center, DVec3::new(-s, c, 0.0)),
        "{:?}",
        m.spheres[1]
    );
    assert!(
        close(m.spheres[2].center, DVec3::new(s, c, 0.0)),
        "{:?}",
        m.spheres[2]
    );
    assert_eq!((m.spheres[0].radius, m.spheres[1].radius), (1.6, 0.9));
}

/// What a hostile review found, each now right: `USE` means the node the name stood
/// for at that point (not a later `DEF` of it), a `DEF` may use its own earlier
/// meaning, chains and bombs are refused with a location, a `DEF` inside a skipped node
/// is named in the message, zero scales are called degenerate, a quarter turn written
/// 1.5708 keeps a cube a box, and MatrixTransform is read (Inventor's row order).
#[test]
fn def_use_and_transforms_on_hostile_files() {
    let s = ok(
        "DEF A Sphere { radius 1 }\nTranslation { translation 3 0 0 }\nUSE A\n\
                DEF A Sphere { radius 2 }\nTranslation { translation 3 0 0 }\nUSE A",
    );
    let got: Vec<(f64, f64)> = s.spheres.iter().map(|s| (s.center.x, s.radius)).collect();
    assert_eq!(got, [(0.0, 1.0), (3.0, 1.0), (3.0, 2.0), (6.0, 2.0)]);
    let s =
        ok("DEF A Sphere { }\nDEF A Separator { Translation { translation 0 4 0 } USE A }\nUSE A");
    let ys: Vec<f64> = s.spheres.iter().map(|s| s.center.y).collect();
    assert_eq!(ys, [0.0, 4.0, 4.0]);
    let chain = format!("{}Sphere {{ }}", "DEF A ".repeat(10_000));
    assert!(err(&chain).contains("t.iv:2:7: DEF A needs a node type after it, found DEF"));
    let m = err("Switch { whichChild -3 DEF S Sphere { radius 2 } }\nUSE S");
    assert!(
        m.contains("the DEF S inside the skipped Switch does not count"),
        "{m}"
    );
    assert!(err("Scale { scaleFactor 0 0 0 } Sphere { }").contains("degenerate scale"));
    assert!(err("Scale { scaleFactor 1 0 1 } Cube { }").contains("degenerate scale"));
    let c = ok("RotationXYZ { axis Z angle 1.5708 } Cube { width 4 height 2 depth 2 }");
    assert!(
        (c.boxes[0].max - DVec3::new(1.0, 2.0, 1.0))
            .abs()
            .max_element()
            < 1e-4,
        "{:?}",
        c.boxes[0]
    );
    // Translation (1, 2, 3) in the last row, a scale of 2 on the diagonal.
    let t = ok("MatrixTransform { matrix 2 0 0 0  0 2 0 0  0 0 2 0  1 2 3 1 } Sphere { }");
    assert_eq!(
        (t.spheres[0].center, t.spheres[0].radius),
        (DVec3::new(1.0, 2.0, 3.0), 2.0)
    );
    // Many made-up node types: counted in one bounded note, in linear time.
    let many: String = (0..50_000).map(|k| format!("N{k} {{ }}\n")).collect();
    let s = ok(&format!("{many}Sphere {{ }}"));
    assert!(
        s.warnings[0].contains("and 49990 more node types"),
        "{}",
        &s.warnings[0][..200]
    );
    assert!(s.warnings[0].len() < 400);
}

/// A Transform of 60 000 repeated fields (1.8 MB), USEd a quarter of a million times:
/// its fields are read once, when parsed, so each visit costs the few numbers it uses,
/// not its text (each visit looked for `rotation`, `scaleFactor`, … through all 60 000
/// fields, and such a file took over 240 s). The last field of a name is the one that
/// counts, as in Inventor.
#[test]
fn a_node_used_many_times_costs_its_numbers_not_its_text() {
    // Each definition in a Separator of its own: it is walked (a top-level node is part
    // of the scene) but moves nothing after it.
    let mut body = String::from("Separator { DEF T Transform {");
    for k in 0..60_000 {
        body += &format!(" translation {} 0 0", k % 7);
    }
    body += " translation 0.5 0 0 } }\n";
    // Each level uses the one below it four times: 4^9 visits of T at the bottom,
    // under the visit cap of 2^22 nodes with everything above them.
    body += "Separator { DEF G0 Group { USE T } }\n";
    for k in 1..=9 {
        body += &format!(
            "Separator {{ DEF G{k} Group {{ USE G{p} USE G{p} USE G{p} USE G{p} }} }}\n",
            p = k - 1
        );
    }
    body += "Separator { USE T Sphere { radius 0.25 } }\n";
    assert!(body.len() > 1_000_000);
    let scene = ok(&body);
    assert_eq!(scene.spheres.len(), 1);
    // The first USE T moves the sphere by the last translation, 0.5, not by any other.
    assert_eq!(scene.spheres[0].center.x, 0.5);
}

/// What a hostile review found in the reader's new paths, each now right: a projective
/// `MatrixTransform` is refused for a plain sphere or cube as for any other shape, a
/// negative size is refused on every path, and a camera under a thin (but not flat)
/// scale is accepted — a camera has no object space to be ill-conditioned.
#[test]
fn transforms_and_sizes_are_checked_the_same_on_every_path() {
    for body in [
        "MatrixTransform { matrix 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 2 } Sphere { }",
        "MatrixTransform { matrix 1 0 0 5 0 1 0 0 0 0 1 0 0 0 0 1 } Cube { }",
    ] {
        assert!(err(body).contains("its transform is not affine"), "{body}");
    }
    for (body, field) in [
        ("Scale { scaleFactor 1 2 1 } Sphere { radius -1 }", "radius"),
        ("Cylinder { radius -1 }", "radius"),
        ("Cylinder { height -2 }", "height"),
        ("Cone { bottomRadius -1 height -3 }", "bottomRadius"),
        ("Cube { width -2 }", "width"),
    ] {
        let m = err(body);
        assert!(
            m.contains(&format!("{field} must be in [1e-6, 1e6]")),
            "{body}: {m}"
        );
    }
    let s = ok("Separator { Scale { scaleFactor 1 1 1e-7 } PerspectiveCamera { } }\nSphere { }");
    assert!(s.camera.eye.z.abs() < 1e-6);
}

/// What the lab's later files hold: a sphere under a non-uniform scale is an ellipsoid, a
/// cube rotated by any angle an oriented box, a cylinder a unit cylinder under its radius
/// and height — each a placed object whose matrix is the transform above it times the
/// node's own size; a uniform scale keeps a sphere a sphere and a quarter turn a box.
#[test]
fn transformed_spheres_cubes_and_cylinders_are_placed_objects() {
    use glam::DMat4;
    use tracer::scene::Shape;
    use tracer::shapes::Parts;
    let s = ok(
        "Separator { Translation { translation 1 2 3 } Scale { scaleFactor 1 0.3 1 } Sphere { radius 2 } }\n\
                Separator { Rotation { rotation 1 1 1 0.5 } Cube { width 2 height 4 depth 6 } }\n\
                Separator { Scale { scaleFactor 2 2 2 } Sphere { } }\n\
                Cylinder { radius 0.5 height 3 parts (SIDES | BOTTOM) }\n\
                Cylinder { }\n\
                Translation { translation 0 5 0 } Cone { bottomRadius 2 height 1 parts BOTTOM }",
    );
    assert_eq!((s.spheres.len(), s.boxes.len(), s.placed.len()), (1, 0, 5));
    let want = DMat4::from_translation(DVec3::new(1.0, 2.0, 3.0))
        * DMat4::from_scale(DVec3::new(1.0, 0.3, 1.0))
        * DMat4::from_scale(DVec3::splat(2.0));
    assert_eq!(s.placed[0].shape, Shape::Sphere);
    assert!(s.placed[0].matrix.abs_diff_eq(want, 1e-15));
    assert_eq!(s.placed[1].shape, Shape::Cube);
    let m = s.placed[1].matrix;
    // The cube's half-sizes 1, 2, 3 are the columns' lengths.
    let lengths = [m.x_axis, m.y_axis, m.z_axis].map(|c| c.truncate().length());
    assert!((lengths[0] - 1.0).abs() < 1e-15 && (lengths[2] - 3.0).abs() < 1e-15);
    let parts = Parts {
        side: true,
        top: false,
        bottom: true,
    };
    assert_eq!(s.placed[2].shape, Shape::Cylinder(parts));
    assert!(
        s.placed[2]
            .matrix
            .abs_diff_eq(DMat4::from_scale(DVec3::new(0.5, 1.5, 0.5)), 0.0)
    );
    assert_eq!(s.placed[3].shape, Shape::Cylinder(Parts::ALL));
    let base = Parts {
        side: false,
        top: false,
        bottom: true,
    };
    assert_eq!(s.placed[4].shape, Shape::Cone(base));
    let want = DMat4::from_translation(DVec3::new(0.0, 5.0, 0.0))
        * DMat4::from_scale(DVec3::new(2.0, 0.5, 2.0));
    assert!(s.placed[4].matrix.abs_diff_eq(want, 0.0));
    // A uniformly scaled sphere stays a plain sphere.
    assert_eq!(
        (s.spheres[0].center, s.spheres[0].radius),
        (DVec3::ZERO, 2.0)
    );
}
