//! Bad input to the native TOML loader: every case is a `SceneError::Invalid` that names the
//! file, the line and column, and the problem.

use prism_scene::{SceneError, parse_toml};
use std::path::Path;

/// A valid camera, to which each test appends what it needs.
const CAMERA: &str = "\
[camera]
position = [0, 1, 5]
look_at = [0, 1, 0]
fov_y = 40
";

/// A valid camera and material `white`, for tests about lights and shapes.
const BASE: &str = "\
[camera]
position = [0, 1, 5]
look_at = [0, 1, 0]
fov_y = 40

[materials.white]
type = \"diffuse\"
color = [0.8, 0.8, 0.8]

[materials.glass]
type = \"dielectric\"
ior = 1.5
";

/// Parses `text` and returns the error's (line, column, message); fails on success or Io.
fn invalid(text: &str) -> (Option<usize>, Option<usize>, String) {
    match parse_toml(text, Path::new("scenes/bad.toml")) {
        Err(SceneError::Invalid {
            path,
            line,
            column,
            message,
        }) => {
            assert_eq!(path, Path::new("scenes/bad.toml"));
            (line, column, message)
        }
        Err(e) => panic!("expected Invalid, got {e:?}"),
        Ok(_) => panic!("expected an error for:\n{text}"),
    }
}

/// The 1-based (line, column) of the first `needle` in `text`, plus `skip` characters.
fn at(text: &str, needle: &str, skip: usize) -> (Option<usize>, Option<usize>) {
    let offset = text
        .find(needle)
        .unwrap_or_else(|| panic!("`{needle}` not in the text"));
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().unwrap().chars().count() + 1 + skip;
    (Some(line), Some(column))
}

/// Asserts that `text` fails at `needle` (+ `skip` characters) with a message containing
/// every one of `parts`.
#[track_caller]
fn assert_invalid(text: &str, needle: &str, skip: usize, parts: &[&str]) {
    let (line, column, message) = invalid(text);
    assert_eq!(
        (line, column),
        at(text, needle, skip),
        "wrong location for: {message}"
    );
    for part in parts {
        assert!(message.contains(part), "`{part}` missing from: {message}");
    }
}

fn with(base: &str, extra: &str) -> String {
    format!("{base}\n{extra}")
}

// --- syntax and structure ------------------------------------------------------------------

#[test]
fn toml_syntax_error_has_line_and_column() {
    let text = with(CAMERA, "background = [0, 0 0]\n");
    assert_invalid(&text, "background = [0, 0 0]", 17, &["TOML syntax error"]);
}

#[test]
fn unclosed_array_is_a_syntax_error() {
    let text = with(
        CAMERA,
        "background = [0, 0, 0\n[materials.a]\ntype = \"mirror\"\n",
    );
    assert_invalid(&text, "[materials.a]", 0, &["TOML syntax error", "comma"]);
}

#[test]
fn unterminated_string_is_a_syntax_error() {
    let text = with(BASE, "[[shapes]]\ntype = \"sphere\nradius = 1\n");
    let (line, _, message) = invalid(&text);
    assert_eq!(line, at(&text, "type = \"sphere", 0).0);
    assert!(message.contains("TOML syntax error"), "{message}");
}

#[test]
fn duplicate_key_is_a_syntax_error() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"mirror\"\n[materials.a]\ntype = \"mirror\"\n",
    );
    let (line, _, message) = invalid(&text);
    assert_eq!(line, Some(8), "{message}");
    assert!(message.contains("TOML syntax error"), "{message}");
}

#[test]
fn display_is_file_line_column_message() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = -1\nmaterial = \"white\"\n",
    );
    let err = parse_toml(&text, Path::new("scenes/x.toml")).unwrap_err();
    assert_eq!(
        err.to_string(),
        "scenes/x.toml:17:10: shape 1 (sphere): radius must be > 0, got -1"
    );
}

#[test]
fn missing_camera() {
    let (line, _, message) = invalid("background = [0, 0, 0]\n");
    assert_eq!(line, None);
    assert!(message.contains("missing [camera]"), "{message}");
}

#[test]
fn empty_file_lacks_a_camera() {
    let (_, _, message) = invalid("");
    assert!(message.contains("missing [camera]"), "{message}");
}

#[test]
fn lights_must_be_an_array_of_tables() {
    let text = with(CAMERA, "[lights]\ntype = \"point\"\n");
    assert_invalid(
        &text,
        "[lights]",
        0,
        &["`lights` must be an array of tables", "[[lights]]"],
    );
}

#[test]
fn shapes_must_be_an_array_of_tables() {
    let text = format!("shapes = 3\n{CAMERA}");
    assert_invalid(&text, "3", 0, &["`shapes` must be an array of tables"]);
}

#[test]
fn materials_must_be_a_table() {
    let text = format!("materials = [1]\n{CAMERA}");
    assert_invalid(&text, "[1]", 0, &["[materials.NAME]"]);
}

#[test]
fn material_must_be_a_table() {
    let text = with(CAMERA, "[materials]\nwhite = 3\n");
    assert_invalid(&text, "3\n", 0, &["material `white` must be a table"]);
}

#[test]
fn wrong_value_type_is_named() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = \"big\"\nmaterial = \"white\"\n",
    );
    assert_invalid(
        &text,
        "\"big\"",
        0,
        &["shape 1 (sphere)", "invalid type", "expected a number"],
    );
}

// --- unknown keys --------------------------------------------------------------------------

#[test]
fn unknown_top_level_key() {
    let text = format!("backgroud = [0, 0, 0]\n{CAMERA}");
    assert_invalid(
        &text,
        "backgroud",
        0,
        &["unknown top-level key `backgroud`", "background, camera"],
    );
}

#[test]
fn unknown_top_level_table() {
    let text = with(CAMERA, "[render]\nspp = 4\n");
    assert_invalid(&text, "render", 0, &["unknown top-level key `render`"]);
}

#[test]
fn unknown_camera_key() {
    let text = with(CAMERA, "").replace("fov_y = 40", "fov = 40");
    assert_invalid(
        &text,
        "fov = 40",
        0,
        &["[camera]", "unknown field `fov`", "`fov_y`"],
    );
}

#[test]
fn unknown_material_key() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"diffuse\"\ncolour = [1, 1, 1]\n",
    );
    assert_invalid(
        &text,
        "colour",
        0,
        &[
            "material `a` (diffuse)",
            "unknown field `colour`",
            "`color`",
        ],
    );
}

#[test]
fn unknown_checker_key() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"diffuse\"\nchecker = { even = [1, 1, 1], odd = [0, 0, 0], size = 2 }\n",
    );
    assert_invalid(&text, "size", 0, &["unknown field `size`", "`cell_size`"]);
}

#[test]
fn key_of_another_shape_type_is_unknown() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 1, 0]\nradius = 2\nmaterial = \"white\"\n",
    );
    assert_invalid(
        &text,
        "radius",
        0,
        &[
            "shape 1 (plane)",
            "unknown field `radius`",
            "`point`, `normal`, `material`",
        ],
    );
}

#[test]
fn unknown_light_key() {
    let text = with(
        CAMERA,
        "[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\npower = 3\n",
    );
    assert_invalid(
        &text,
        "power",
        0,
        &["light 1 (point)", "unknown field `power`", "`intensity`"],
    );
}

#[test]
fn unknown_transform_key() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"mesh\"\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2]]\nmaterial = \"white\"\ntransform = { rotate = [0, 90, 0] }\n",
    );
    assert_invalid(
        &text,
        "rotate",
        0,
        &["unknown field `rotate`", "`rotate_degrees`"],
    );
}

#[test]
fn background_after_a_header_is_explained() {
    let text = with(CAMERA, "background = [0, 0, 0]\n");
    assert_invalid(
        &text,
        "background",
        0,
        &["[camera]", "top-level key", "above the first [header]"],
    );
}

#[test]
fn unknown_material_type() {
    let text = with(CAMERA, "[materials.a]\ntype = \"glass\"\nior = 1.5\n");
    assert_invalid(
        &text,
        "\"glass\"",
        0,
        &["material `a`", "unknown type \"glass\"", "\"dielectric\""],
    );
}

#[test]
fn unknown_shape_type() {
    let text = with(BASE, "[[shapes]]\ntype = \"cube\"\n");
    assert_invalid(
        &text,
        "\"cube\"",
        0,
        &["shape 1", "unknown type \"cube\"", "\"box\""],
    );
}

#[test]
fn unknown_light_type() {
    let text = with(CAMERA, "[[lights]]\ntype = \"area\"\n");
    assert_invalid(
        &text,
        "\"area\"",
        0,
        &["light 1", "unknown type \"area\"", "\"spot\""],
    );
}

#[test]
fn missing_type() {
    let text = with(BASE, "[[shapes]]\ncenter = [0, 0, 0]\n");
    assert_invalid(
        &text,
        "[[shapes]]",
        0,
        &["shape 1: missing `type`", "\"sphere\""],
    );
}

#[test]
fn type_must_be_a_string() {
    let text = with(CAMERA, "[[lights]]\ntype = 1\n");
    assert_invalid(&text, "type = 1", 7, &["light 1: `type` must be a string"]);
}

// --- references and required fields ---------------------------------------------------------

#[test]
fn unknown_material_name_lists_defined_ones() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"whte\"\n",
    );
    assert_invalid(
        &text,
        "\"whte\"",
        0,
        &[
            "shape 1 (sphere)",
            "unknown material `whte`",
            "defined materials: white, glass",
        ],
    );
}

#[test]
fn unknown_material_name_without_materials() {
    let text = with(
        CAMERA,
        "[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"white\"\n",
    );
    assert_invalid(&text, "\"white\"", 0, &["no materials are defined"]);
}

#[test]
fn missing_required_field_names_the_table() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nmaterial = \"white\"\n",
    );
    assert_invalid(
        &text,
        "[[shapes]]",
        0,
        &["shape 1 (sphere)", "missing field `radius`"],
    );
}

#[test]
fn missing_camera_field() {
    let text = CAMERA.replace("fov_y = 40\n", "");
    assert_invalid(&text, "[camera]", 0, &["[camera]", "missing field `fov_y`"]);
}

#[test]
fn shapes_are_counted_from_one() {
    let sphere =
        "[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"white\"\n";
    let text = with(
        BASE,
        &format!("{sphere}{}", sphere.replace("radius = 1", "radius = 0")),
    );
    assert_invalid(
        &text,
        "radius = 0",
        9,
        &["shape 2 (sphere): radius must be > 0, got 0"],
    );
}

// --- numbers ---------------------------------------------------------------------------------

#[test]
fn negative_radius() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = -1\nmaterial = \"white\"\n",
    );
    assert_invalid(&text, "-1", 0, &["radius must be > 0, got -1"]);
}

#[test]
fn zero_disk_radius() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"disk\"\ncenter = [0, 0, 0]\nnormal = [0, 1, 0]\nradius = 0.0\nmaterial = \"white\"\n",
    );
    assert_invalid(
        &text,
        "0.0",
        0,
        &["shape 1 (disk): radius must be > 0, got 0"],
    );
}

#[test]
fn nan_in_a_vector_points_at_the_number() {
    let text = CAMERA.replace("position = [0, 1, 5]", "position = [0, nan, 5]");
    assert_invalid(
        &text,
        "nan",
        0,
        &["[camera]", "expected a finite number, got nan"],
    );
}

#[test]
fn infinity_is_refused() {
    let text = with(
        CAMERA,
        "[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\nintensity = inf\n",
    );
    assert_invalid(&text, "inf", 0, &["light 1 (point)", "got inf"]);
}

#[test]
fn negative_infinity_is_refused() {
    let text = CAMERA.replace("fov_y = 40", "fov_y = -inf");
    assert_invalid(&text, "-inf", 0, &["got -inf"]);
}

#[test]
fn nan_deep_in_a_mesh_points_at_the_number() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"mesh\"\npositions = [[0, 0, 0], [1, 0, 0], [0, +nan, 0]]\ntriangles = [[0, 1, 2]]\nmaterial = \"white\"\n",
    );
    assert_invalid(&text, "+nan", 0, &["shape 1 (mesh)", "got nan"]);
}

#[test]
fn nan_scale_is_refused() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"mesh\"\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2]]\nmaterial = \"white\"\ntransform = { scale = nan }\n",
    );
    assert_invalid(&text, "nan", 0, &["got nan"]);
}

#[test]
fn nan_in_a_checker_is_refused() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"diffuse\"\nchecker = { even = [1, 1, 1], odd = [0, 0, 0], cell_size = nan }\n",
    );
    assert_invalid(&text, "nan", 0, &["got nan"]);
}

#[test]
fn number_too_large_for_f32() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1e39\nmaterial = \"white\"\n",
    );
    assert_invalid(&text, "1e39", 0, &["too large"]);
}

#[test]
fn light_strength_overflow() {
    let text = with(
        CAMERA,
        "[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\ncolor = [1e30, 1, 1]\nintensity = 1e30\n",
    );
    assert_invalid(&text, "intensity = 1e30", 12, &["overflows"]);
}

// --- directions and the camera -------------------------------------------------------------

#[test]
fn zero_plane_normal() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 0, 0]\nmaterial = \"white\"\n",
    );
    assert_invalid(
        &text,
        "normal = [",
        9,
        &["shape 1 (plane): normal must be a non-zero direction, got [0, 0, 0]"],
    );
}

#[test]
fn zero_light_direction() {
    let text = with(
        CAMERA,
        "[[lights]]\ntype = \"directional\"\ndirection = [0, 0, 0]\nintensity = 1\n",
    );
    assert_invalid(
        &text,
        "[0, 0, 0]",
        0,
        &["light 1 (directional): direction must be a non-zero direction"],
    );
}

#[test]
fn zero_camera_up() {
    let text = CAMERA.replace("fov_y = 40", "fov_y = 40\nup = [0, 0, 0]");
    assert_invalid(
        &text,
        "[0, 0, 0]",
        0,
        &["[camera]: up must be a non-zero direction"],
    );
}

#[test]
fn camera_up_parallel_to_view() {
    let text = CAMERA.replace("look_at = [0, 1, 0]", "look_at = [0, -3, 5]");
    let text = text.replace("fov_y = 40", "fov_y = 40\nup = [0, 2, 0]");
    assert_invalid(
        &text,
        "[0, 2, 0]",
        0,
        &["[camera]: up", "parallel to the view direction"],
    );
}

#[test]
fn camera_default_up_parallel_to_view_points_at_the_table() {
    let text = CAMERA.replace("look_at = [0, 1, 0]", "look_at = [0, 9, 5]");
    assert_invalid(&text, "[camera]", 0, &["parallel to the view direction"]);
}

#[test]
fn camera_look_at_equals_position() {
    let text = CAMERA.replace("look_at = [0, 1, 0]", "look_at = [0, 1, 5]");
    assert_invalid(
        &text,
        "[0, 1, 5]\nfov",
        0,
        &["look_at must differ from position"],
    );
}

#[test]
fn fov_out_of_range() {
    for fov in ["0", "180", "-5", "270.5"] {
        let text = CAMERA.replace("fov_y = 40", &format!("fov_y = {fov}"));
        assert_invalid(&text, "fov_y", 8, &["fov_y must be in (0, 180) degrees"]);
    }
}

// --- materials -------------------------------------------------------------------------------

#[test]
fn ior_below_one() {
    let text = with(CAMERA, "[materials.a]\ntype = \"dielectric\"\nior = 0.9\n");
    assert_invalid(
        &text,
        "0.9",
        0,
        &["material `a` (dielectric): ior must be ≥ 1", "got 0.9"],
    );
}

#[test]
fn reflectance_above_one_names_the_channel() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"diffuse\"\ncolor = [0.5, 1.2, 0.5]\n",
    );
    assert_invalid(
        &text,
        "1.2",
        0,
        &["color is a reflectance", "[0, 1]", "green is 1.2"],
    );
}

#[test]
fn negative_mirror_tint() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"mirror\"\ntint = [1, 1, -0.5]\n",
    );
    assert_invalid(&text, "-0.5", 0, &["tint is a reflectance", "blue is -0.5"]);
}

#[test]
fn checker_colour_out_of_range() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"diffuse\"\nchecker = { even = [1, 1, 1], odd = [2, 0, 0] }\n",
    );
    assert_invalid(
        &text,
        "2, 0, 0",
        0,
        &["checker: odd is a reflectance", "red is 2"],
    );
}

#[test]
fn checker_missing_odd() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"diffuse\"\nchecker = { even = [1, 1, 1] }\n",
    );
    assert_invalid(&text, "{ even", 0, &["missing field `odd`"]);
}

#[test]
fn checker_zero_cell_size() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"diffuse\"\nchecker = { even = [1, 1, 1], odd = [0, 0, 0], cell_size = 0 }\n",
    );
    assert_invalid(&text, "cell_size = 0", 12, &["cell_size must be > 0"]);
}

#[test]
fn checker_parallel_axes() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"diffuse\"\nchecker = { even = [1, 1, 1], odd = [0, 0, 0], v_axis = [-2, 0, 0] }\n",
    );
    assert_invalid(
        &text,
        "[-2, 0, 0]",
        0,
        &["u_axis [1, 0, 0] and v_axis [-1, 0, 0] are parallel"],
    );
}

#[test]
fn color_and_checker_together() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"diffuse\"\ncolor = [1, 1, 1]\nchecker = { even = [1, 1, 1], odd = [0, 0, 0] }\n",
    );
    assert_invalid(&text, "{ even", 0, &["either color or checker, not both"]);
}

#[test]
fn diffuse_without_colour() {
    let text = with(CAMERA, "[materials.a]\ntype = \"diffuse\"\n");
    assert_invalid(
        &text,
        "[materials.a]",
        0,
        &["needs color = [r, g, b] or checker"],
    );
}

#[test]
fn specularity_out_of_range() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"partial_specular\"\ncolor = [1, 1, 1]\nspecularity = 1.5\n",
    );
    assert_invalid(&text, "1.5", 0, &["specularity must be in [0, 1], got 1.5"]);
}

#[test]
fn absorption_and_attenuation_together() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"dielectric\"\nior = 1.5\nabsorption = [1, 1, 1]\nattenuation_color = [0.5, 0.5, 0.5]\nattenuation_distance = 1\n",
    );
    assert_invalid(
        &text,
        "[0.5, 0.5, 0.5]",
        0,
        &["give absorption, or attenuation_color with attenuation_distance, not both"],
    );
}

#[test]
fn attenuation_colour_zero() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"dielectric\"\nior = 1.5\nattenuation_color = [0.5, 0, 0.5]\nattenuation_distance = 1\n",
    );
    assert_invalid(
        &text,
        "0, 0.5]",
        0,
        &["attenuation_color must be in (0, 1]", "green is 0"],
    );
}

#[test]
fn attenuation_colour_above_one() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"dielectric\"\nior = 1.5\nattenuation_color = [0.5, 0.5, 1.01]\nattenuation_distance = 1\n",
    );
    assert_invalid(&text, "1.01", 0, &["blue is 1.01"]);
}

#[test]
fn attenuation_distance_zero() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"dielectric\"\nior = 1.5\nattenuation_color = [0.5, 0.5, 0.5]\nattenuation_distance = 0\n",
    );
    assert_invalid(
        &text,
        "attenuation_distance = 0",
        23,
        &["attenuation_distance must be > 0"],
    );
}

#[test]
fn attenuation_colour_without_distance() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"dielectric\"\nior = 1.5\nattenuation_color = [0.5, 0.5, 0.5]\n",
    );
    assert_invalid(
        &text,
        "[0.5",
        0,
        &["attenuation_color needs attenuation_distance"],
    );
}

#[test]
fn attenuation_distance_without_colour() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"dielectric\"\nior = 1.5\nattenuation_distance = 2\n",
    );
    assert_invalid(
        &text,
        "= 2",
        2,
        &["attenuation_distance needs attenuation_color"],
    );
}

#[test]
fn negative_absorption() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"dielectric\"\nior = 1.5\nabsorption = [0, -1, 0]\n",
    );
    assert_invalid(&text, "-1", 0, &["absorption must be ≥ 0", "green is -1"]);
}

// --- lights ----------------------------------------------------------------------------------

#[test]
fn negative_intensity() {
    let text = with(
        CAMERA,
        "[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\nintensity = -3\n",
    );
    assert_invalid(
        &text,
        "-3",
        0,
        &["light 1 (point): intensity must be ≥ 0, got -3"],
    );
}

#[test]
fn negative_light_colour() {
    let text = with(
        CAMERA,
        "[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\ncolor = [-1, 1, 1]\nintensity = 3\n",
    );
    assert_invalid(&text, "-1", 0, &["color must be ≥ 0", "red is -1"]);
}

#[test]
fn negative_background() {
    let text = format!("background = [0, 0, -0.1]\n{CAMERA}");
    assert_invalid(
        &text,
        "-0.1",
        0,
        &["background must be ≥ 0", "blue is -0.1"],
    );
}

#[test]
fn spot_inner_not_below_outer() {
    let text = with(
        CAMERA,
        "[[lights]]\ntype = \"spot\"\nposition = [0, 1, 0]\ndirection = [0, -1, 0]\nintensity = 3\ninner_cone = 30\nouter_cone = 30\n",
    );
    assert_invalid(
        &text,
        "inner_cone = 30",
        13,
        &[
            "inner_cone must be in [0, outer_cone)",
            "inner_cone 30, outer_cone 30",
        ],
    );
}

#[test]
fn spot_inner_above_default_outer() {
    let text = with(
        CAMERA,
        "[[lights]]\ntype = \"spot\"\nposition = [0, 1, 0]\ndirection = [0, -1, 0]\nintensity = 3\ninner_cone = 50\n",
    );
    assert_invalid(&text, "50", 0, &["outer_cone 45 (the default)"]);
}

#[test]
fn spot_negative_inner() {
    let text = with(
        CAMERA,
        "[[lights]]\ntype = \"spot\"\nposition = [0, 1, 0]\ndirection = [0, -1, 0]\nintensity = 3\ninner_cone = -1\n",
    );
    assert_invalid(
        &text,
        "inner_cone = -1",
        13,
        &["inner_cone must be in [0, outer_cone)"],
    );
}

#[test]
fn spot_outer_beyond_90() {
    let text = with(
        CAMERA,
        "[[lights]]\ntype = \"spot\"\nposition = [0, 1, 0]\ndirection = [0, -1, 0]\nintensity = 3\nouter_cone = 91\n",
    );
    assert_invalid(
        &text,
        "91",
        0,
        &["outer_cone must be in (0, 90] degrees, got 91"],
    );
}

// --- shapes ----------------------------------------------------------------------------------

#[test]
fn box_min_not_below_max() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"box\"\nmin = [0, 2, 0]\nmax = [1, 1, 1]\nmaterial = \"white\"\n",
    );
    assert_invalid(
        &text,
        "1, 1]",
        0,
        &["min must be < max on every axis; on y, min is 2 and max is 1"],
    );
}

#[test]
fn degenerate_triangle() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"triangle\"\nvertices = [[0, 0, 0], [1, 1, 1], [2, 2, 2]]\nmaterial = \"white\"\n",
    );
    assert_invalid(
        &text,
        "[[0, 0, 0]",
        0,
        &["shape 1 (triangle)", "collinear or coincide"],
    );
}

#[test]
fn mesh_index_out_of_range() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"mesh\"\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2], [2, 1, 3]]\nmaterial = \"white\"\n",
    );
    assert_invalid(
        &text,
        "3]]",
        0,
        &["shape 1 (mesh): triangle 1 refers to vertex 3, but there are only 3 positions"],
    );
}

#[test]
fn mesh_negative_index() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"mesh\"\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, -1, 2]]\nmaterial = \"white\"\n",
    );
    assert_invalid(&text, "-1", 0, &["invalid value: integer `-1`"]);
}

#[test]
fn mesh_without_triangles() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"mesh\"\npositions = []\ntriangles = []\nmaterial = \"white\"\n",
    );
    assert_invalid(&text, "triangles = []", 12, &["triangles is empty"]);
}

#[test]
fn mesh_normals_count() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"mesh\"\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\nnormals = [[0, 0, 1]]\ntriangles = [[0, 1, 2]]\nmaterial = \"white\"\n",
    );
    assert_invalid(
        &text,
        "[[0, 0, 1]]",
        0,
        &["normals must have one entry per position (3), got 1"],
    );
}

#[test]
fn mesh_zero_normal() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"mesh\"\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\nnormals = [[0, 0, 1], [0, 0, 0], [0, 0, 1]]\ntriangles = [[0, 1, 2]]\nmaterial = \"white\"\n",
    );
    assert_invalid(
        &text,
        "[0, 0, 0], [0, 0, 1]]",
        0,
        &["normals[1] must be a non-zero direction"],
    );
}

#[test]
fn mesh_uvs_count() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"mesh\"\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\nuvs = [[0, 0], [1, 0], [0, 1], [1, 1]]\ntriangles = [[0, 1, 2]]\nmaterial = \"white\"\n",
    );
    assert_invalid(
        &text,
        "[[0, 0], [1",
        0,
        &["uvs must have one entry per position (3), got 4"],
    );
}

#[test]
fn mesh_zero_scale() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"mesh\"\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2]]\nmaterial = \"white\"\ntransform = { scale = [1, 0, 1] }\n",
    );
    assert_invalid(
        &text,
        "0, 1] }",
        0,
        &["scale must not be 0 on any axis; y is 0"],
    );
}

// --- array lengths ---------------------------------------------------------------------------

#[test]
fn vector_with_two_components() {
    let text = CAMERA.replace("position = [0, 1, 5]", "position = [0, 1]");
    assert_invalid(
        &text,
        "[0, 1]",
        0,
        &["expected an array of exactly 3 values, got 2 values"],
    );
}

#[test]
fn colour_with_four_components() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"mirror\"\ntint = [1, 1, 1, 1]\n",
    );
    assert_invalid(
        &text,
        "[1, 1, 1, 1]",
        0,
        &["material `a` (mirror)", "exactly 3 values, got 4"],
    );
}

#[test]
fn triangle_with_two_vertices() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"triangle\"\nvertices = [[0, 0, 0], [1, 0, 0]]\nmaterial = \"white\"\n",
    );
    assert_invalid(&text, "[[0, 0, 0]", 0, &["exactly 3 values, got 2"]);
}

#[test]
fn mesh_position_with_two_components_points_at_it() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"mesh\"\npositions = [[0, 0, 0], [1, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2]]\nmaterial = \"white\"\n",
    );
    assert_invalid(&text, "[1, 0]", 0, &["exactly 3 values, got 2"]);
}

#[test]
fn mesh_triangle_with_four_indices() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"mesh\"\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2, 0]]\nmaterial = \"white\"\n",
    );
    assert_invalid(&text, "[0, 1, 2, 0]", 0, &["exactly 3 values, got 4"]);
}

#[test]
fn uv_with_three_components() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"mesh\"\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\nuvs = [[0, 0], [1, 0, 0], [0, 1]]\ntriangles = [[0, 1, 2]]\nmaterial = \"white\"\n",
    );
    assert_invalid(&text, "[1, 0, 0], [0, 1]]", 0, &["exactly 2 values, got 3"]);
}

#[test]
fn scale_with_two_components() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"mesh\"\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2]]\nmaterial = \"white\"\ntransform = { scale = [1, 2] }\n",
    );
    assert_invalid(&text, "[1, 2]", 0, &["exactly 3 values, got 2"]);
}

// --- robustness ------------------------------------------------------------------------------

#[test]
fn crlf_line_endings_count_lines_alike() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = -1\nmaterial = \"white\"\n",
    );
    let crlf = text.replace('\n', "\r\n");
    assert_eq!(invalid(&crlf).0, invalid(&text).0);
    assert_eq!(invalid(&crlf).1, invalid(&text).1);
}

#[test]
fn no_prefix_of_a_real_scene_panics() {
    let text = include_str!("../../../scenes/showcase.toml");
    let mut cut = 0;
    while cut < text.len() {
        let _ = parse_toml(&text[..cut], Path::new("cut.toml"));
        cut += 1;
        while !text.is_char_boundary(cut) {
            cut += 1;
        }
    }
}

#[test]
fn no_scene_with_one_line_removed_panics() {
    let text = include_str!("../../../scenes/whitted-classic.toml");
    let lines: Vec<&str> = text.lines().collect();
    for skip in 0..lines.len() {
        let mut t: Vec<&str> = lines.clone();
        t.remove(skip);
        let _ = parse_toml(&t.join("\n"), Path::new("cut.toml"));
    }
}

#[test]
fn mesh_scale_too_small_to_invert() {
    let text = with(
        BASE,
        "[[shapes]]\ntype = \"mesh\"\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2]]\nmaterial = \"white\"\ntransform = { scale = 1e-20 }\n",
    );
    assert_invalid(
        &text,
        "1e-20",
        0,
        &["transform: the matrix is not invertible"],
    );
}

#[test]
fn thin_dielectric_with_absorption() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"dielectric\"\nior = 1.5\nthin = true\nabsorption = [1, 1, 1]\n",
    );
    assert_invalid(
        &text,
        "[1, 1, 1]",
        0,
        &["thin dielectric (thin = true) has no inside to absorb in"],
    );
}

#[test]
fn tint_on_solid_glass() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"dielectric\"\nior = 1.5\ntint = [0.5, 0.5, 0.5]\n",
    );
    assert_invalid(&text, "[0.5", 0, &["tint is for thin dielectrics"]);
}

#[test]
fn thin_tint_above_one() {
    let text = with(
        CAMERA,
        "[materials.a]\ntype = \"dielectric\"\nior = 1.5\nthin = true\ntint = [0.5, 1.5, 0.5]\n",
    );
    assert_invalid(&text, "1.5, 0.5]", 0, &["tint"]);
}
