//! Loading model files: what each check reports and where, on the shipped
//! models and edits of them; and that no edit makes loading panic.

use super::*;

const TWO_LINK: &str = include_str!("../../../models/two_link.toml");
const ONE_LINK: &str = include_str!("../../../models/one_link.toml");

fn errors(text: &str) -> ModelErrors {
    match parse_str("models/bad.toml", text) {
        Ok(_) => panic!("expected errors for:\n{text}"),
        Err(e) => e,
    }
}

/// The two-link file with `from` replaced by `to` (which must occur).
fn two_link_with(from: &str, to: &str) -> String {
    assert!(TWO_LINK.contains(from), "{from:?} not in two_link.toml");
    TWO_LINK.replacen(from, to, 1)
}

/// (line, col) of the first occurrence of `needle` in `text`, 1-based.
fn pos_of(text: &str, needle: &str) -> (usize, usize) {
    let at = text.find(needle).expect("needle present");
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    let col = at - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    (line, col)
}

fn only(errs: &ModelErrors) -> &ModelError {
    assert_eq!(errs.len(), 1, "{errs}");
    &errs.0[0]
}

#[test]
fn shipped_models_load() {
    let two = parse_str("models/two_link.toml", TWO_LINK).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(two.name, "two_link");
    assert_eq!(two.n, 2);
    assert_eq!(two.inertia_form, InertiaForm::UpperTriangle);
    assert_eq!(two.inertia[1][0].text, "a2 + a3*cos(q2)");
    assert_eq!(two.inertia[1][0], two.inertia[0][1]);
    let names: Vec<&str> = two.parameters.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["a1", "a2", "a3", "a4", "a5"]);
    assert_eq!(two.parameter("a5"), Some(45.366));
    assert_eq!(two.coriolis.as_ref().map(Vec::len), Some(2));
    let k: Vec<f64> = two.stiffness.iter().map(|c| c.value).collect();
    assert_eq!(k, [10.0, 5.0]);
    assert_eq!(two.gains.l2, two.gains.l1);
    let lim = two.limits.as_ref().expect("limits");
    assert_eq!(lim.upper, [core::f64::consts::PI; 2]);
    assert_eq!(two.scenario.dq1, [1.0, 1.0]);
    assert_eq!(
        two.scenario.reference[0],
        Reference::Sinusoid {
            amplitude: 1.0,
            omega: 1.0,
            phase: 0.0,
            offset: 0.0
        }
    );
    // Expression spans map to the file text.
    let d11 = &two.inertia[0][0];
    assert_eq!(
        &TWO_LINK[d11.file_span(&d11.expr.span)],
        "a1 + 2*a3*cos(q2)"
    );

    let one = parse_str("models/one_link.toml", ONE_LINK).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!((one.name.as_str(), one.n), ("one_link", 1));
    assert_eq!(one.parameter("mgl"), Some(5.0));
    assert!(one.coriolis.is_none());
    assert_eq!(one.scenario.dq1, [0.0]);
    assert_eq!(
        (one.gains.l1, one.gains.kd, one.gains.lambda1),
        (vec![50.0], vec![20.0], vec![10.0])
    );
}

#[test]
fn gains_are_one_number_or_one_per_joint() {
    let file = TWO_LINK.replace("kd = ", "kd = [4.0, 0.5] # per joint\nold_kd = ");
    let file = file.replace("old_kd = ", "#");
    let two = parse_str("models/two_link.toml", &file).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(two.gains.kd, [4.0, 0.5]);
    assert_eq!(
        two.gains.l1, [two.gains.l1[0]; 2],
        "a number means every joint"
    );
    assert_eq!(two.gains.uniform(), None);

    let short = TWO_LINK.replace("kd = ", "kd = [4.0] #");
    let e = parse_str("models/two_link.toml", &short)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("gain `kd` has 1 values, the arm has 2 joints"),
        "{e}"
    );
    let negative = TWO_LINK.replace("kd = ", "kd = [4.0, -1] #");
    let e = parse_str("models/two_link.toml", &negative)
        .unwrap_err()
        .to_string();
    assert!(e.contains("gain `kd` must be positive"), "{e}");
    let text = TWO_LINK.replace("kd = ", "kd = \"ten\" #");
    let e = parse_str("models/two_link.toml", &text)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("a number (every joint) or an array of numbers"),
        "{e}"
    );
}

/// The two-link file with `table` (a `[drive]` table) before `[scenario]`.
fn two_link_with_drive(table: &str) -> String {
    two_link_with("[scenario]", &format!("{table}\n\n[scenario]"))
}

#[test]
fn drive_table_is_optional_and_fills_defaults() {
    let two = parse_str("models/two_link.toml", TWO_LINK).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(two.drive, None, "no [drive] table: the ideal drive");

    let text = two_link_with_drive(
        "[drive]\ndelay = 1.5\nmeasurement_delay = \"a3/a3\"\nmotor_coulomb = 0.5\n\
         link_coulomb = [0.25, \"a3\"]\nfriction_velocity = 2e-3",
    );
    let two = parse_str("models/two_link.toml", &text).unwrap_or_else(|e| panic!("{e}"));
    let d = two.drive.expect("a [drive] table");
    assert_eq!(
        d,
        fjcore::Drive {
            delay: 1.5,
            measurement_delay: 1.0,
            motor_coulomb: vec![0.5, 0.5],
            link_coulomb: vec![0.25, 0.16],
            link_viscous: vec![0.0, 0.0],
            friction_velocity: 2e-3,
        },
        "one number means every joint; what is left out is 0"
    );

    let empty = parse_str("models/two_link.toml", &two_link_with_drive("[drive]"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        empty.drive,
        Some(fjcore::Drive::<[f64; 2]>::IDEAL.map(|v| v.to_vec()))
    );
}

#[test]
fn drive_values_are_checked_where_written() {
    let cases: [(&str, &str, &str); 6] = [
        (
            "link_viscous = [0.1, -2.0]",
            "-2.0",
            "joint 2: link viscous friction -2 is negative",
        ),
        (
            "motor_coulomb = \"-a3\"",
            "\"-a3\"",
            "motor Coulomb friction -0.16 is negative",
        ),
        (
            "link_coulomb = [0.1, 0.1, 0.1]",
            "[0.1, 0.1, 0.1]",
            "`drive.link_coulomb` has 3 entries, expected 2",
        ),
        (
            "measurement_delay = -0.5",
            "-0.5",
            "`drive.measurement_delay` must not be negative",
        ),
        (
            "friction_velocity = \"1/0\"",
            "1/0",
            "the constant `1/0` overflows to infinity",
        ),
        ("delay = nan", "nan", "`drive.delay` is not a finite number"),
    ];
    for (line, at, message) in cases {
        let text = two_link_with_drive(&format!("[drive]\n{line}"));
        let errs = errors(&text);
        let e = only(&errs);
        assert!(e.message.contains(message), "{line}: {e}");
        let drive = text.find("[drive]").expect("the table");
        let (l, c) = pos_of(&text[drive..], at);
        let table_line = pos_of(&text, "[drive]").0;
        assert_eq!(e.location(), (table_line + l - 1, c), "{line}: {e}");
    }
    let text = two_link_with_drive("[drive]\nmotor_viscous = 0.1");
    let errs = errors(&text);
    let e = only(&errs);
    assert_eq!(e.message, "unknown field `motor_viscous`");
    assert_eq!(e.location(), pos_of(&text, "motor_viscous"));
}

#[test]
fn presets_are_gain_sets_checked_like_gains() {
    let two = parse_str("models/two_link.toml", TWO_LINK).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(two.presets.len(), 1);
    let (name, tuned) = &two.presets[0];
    assert_eq!(name, "tuned");
    assert_eq!(tuned.kd, [23.4, 23.4]);
    assert_ne!(*tuned, two.gains);
    let text = two_link_with(
        "[presets.tuned]\nlambda1 = 10.5",
        "[presets.tuned]\nlambda1 = -1.0",
    );
    let errs = errors(&text);
    let e = only(&errs);
    assert!(
        e.to_string().contains("gain `lambda1` must be positive"),
        "{e}"
    );
    assert_eq!(e.location(), pos_of(&text, "-1.0"));
    let text = two_link_with(
        "[presets.tuned]\nlambda1 = 10.5",
        "[presets.tuned]\nlambda = 10.5",
    );
    assert!(
        errors(&text).to_string().contains("lambda"),
        "unknown key refused"
    );
}

#[test]
fn load_reads_the_file_from_disk() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/two_link.toml");
    let m = load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(m.n, 2);
    let e = load(Path::new("no/such/model.toml")).unwrap_err();
    assert!(e.to_string().contains("cannot read model file"), "{e}");
}

#[test]
fn unknown_symbol_points_into_the_expression() {
    let text = two_link_with(
        "a4*cos(q1 + q2) + a5*cos(q1)",
        "a4*cos(q1 + q2) + a6*cos(q1)",
    );
    let errs = errors(&text);
    let e = only(&errs);
    assert_eq!(e.message, "unknown symbol `a6`");
    assert_eq!(e.location(), pos_of(&text, "a6"));
    assert_eq!(e.snippet(), "a6");
    assert_eq!(e.help.as_deref(), Some("did you mean `a5`?"));
    let shown = e.to_string();
    assert!(
        shown.contains(&format!(
            "models/bad.toml:{}:{}",
            e.location().0,
            e.location().1
        )),
        "{shown}"
    );
    assert!(
        shown.contains("^^ not a parameter or joint variable"),
        "{shown}"
    );
}

#[test]
fn joint_variable_beyond_n() {
    let text = two_link_with("[\"a2\"],", "[\"a2 + q3\"],");
    let e = only(&errors(&text)).clone();
    assert_eq!(e.message, "unknown symbol `q3`");
    assert_eq!(e.location(), pos_of(&text, "q3"));
    assert!(e.label.contains("2 joints"), "{e}");
    assert!(e.notes.iter().any(|n| n.contains("joints = 2")), "{e}");
}

#[test]
fn velocity_outside_coriolis() {
    let text = two_link_with("\"a4*cos(q1 + q2)\"]", "\"a4*cos(q1 + q2)*dq1\"]");
    let e = only(&errors(&text)).clone();
    assert!(
        e.message.contains("`dq1` is not allowed in `gravity`"),
        "{e}"
    );
    assert_eq!(e.location(), pos_of(&text, "dq1\"]"));
}

#[test]
fn expression_syntax_error_is_mapped_into_the_file() {
    let text = two_link_with("\"a2 + a3*cos(q2)\"", "\"a2 + a3*cos(q2\"");
    let e = only(&errors(&text)).clone();
    assert!(
        e.message.starts_with("invalid expression in `inertia`"),
        "{e}"
    );
    let (line, _) = pos_of(&text, "a2 + a3*cos(q2\"");
    assert_eq!(e.location().0, line);
    assert!(e.span.start > text.find("a2 + a3*cos(q2\"").unwrap(), "{e}");
}

#[test]
fn escaped_strings_map_to_the_string_start() {
    let text = two_link_with("[\"a2\"],", "[\"a\\u0032 + zz\"],");
    let e = only(&errors(&text)).clone();
    assert_eq!(e.message, "unknown symbol `zz`");
    assert_eq!(e.location(), pos_of(&text, "\"a\\u0032"));
}

#[test]
fn unknown_field_suggests_the_closest() {
    let text = two_link_with("stiffness =", "stifness =");
    let e = only(&errors(&text)).clone();
    assert_eq!(e.message, "unknown field `stifness`");
    assert_eq!(e.help.as_deref(), Some("did you mean `stiffness`?"));
    assert_eq!(e.location(), pos_of(&text, "stifness"));
}

#[test]
fn missing_field_and_wrong_type() {
    let text = two_link_with("kd = 15.0\n", "");
    let e = only(&errors(&text)).clone();
    assert_eq!(e.message, "missing field `kd`");
    assert_eq!(e.location(), pos_of(&text, "[gains]"));

    let text = two_link_with("joints = 2", "joints = \"two\"");
    let e = only(&errors(&text)).clone();
    assert_eq!(e.message, "wrong type for `joints`");
    assert_eq!(e.label, "expected an integer, found string \"two\"");
    assert_eq!(e.location(), pos_of(&text, "\"two\""));
}

#[test]
fn toml_syntax_error() {
    let text = two_link_with("a3 = 0.16", "a3 = = 0.16");
    let errs = errors(&text);
    let e = &errs.0[0];
    assert!(e.message.starts_with("TOML syntax"), "{e}");
    assert_eq!(e.location().0, pos_of(&text, "a3 = =").0);
}

#[test]
fn shapes() {
    let text = two_link_with("[\"a2\"],", "[\"a2\", \"a1\", \"a3\"],");
    let e = only(&errors(&text)).clone();
    assert!(
        e.message
            .contains("neither a full 2×2 matrix nor its upper triangle"),
        "{e}"
    );
    assert_eq!(e.location(), pos_of(&text, "[\"a2\", \"a1\""));

    let text = two_link_with("stiffness = [10.0, 5.0]", "stiffness = [10.0]");
    let e = only(&errors(&text)).clone();
    assert_eq!(e.message, "`stiffness` has 1 entry, expected 2");
    assert_eq!(e.location(), pos_of(&text, "[10.0]"));

    let text = two_link_with("joints = 2", "joints = 9");
    let e = only(&errors(&text)).clone();
    assert!(e.message.contains("between 1 and 7"), "{e}");
}

#[test]
fn values_and_many_errors_at_once() {
    let text = two_link_with(
        "actuator_damping = [4.0, 0.5]",
        "actuator_damping = [4.0, \"a2 - 1\"]",
    )
    .replacen("k2 = 180.0", "k2 = -1", 1)
    .replacen("a2 = 0.116", "a2 = 0.116\npi = 3", 1)
    .replacen(
        "kind = \"sinusoid\", amplitude",
        "kind = \"sinusiod\", amplitude",
        1,
    )
    .replacen("lower = [\"-pi\", \"-pi\"]", "lower = [\"-pi\", 4]", 1);
    let errs = errors(&text);
    let msgs: Vec<&str> = errs.iter().map(|e| e.message.as_str()).collect();
    assert_eq!(errs.len(), 5, "{errs}");
    assert!(msgs[0].contains("`pi` is reserved"), "{msgs:?}");
    assert!(msgs[1].contains("(B2) must be positive"), "{msgs:?}");
    assert_eq!(errs.0[1].label, "evaluates to -0.884");
    assert!(msgs[2].contains("gain `k2` must be positive"), "{msgs:?}");
    assert!(msgs[3].contains("lower limit 4"), "{msgs:?}");
    assert!(
        msgs[4].contains("unknown reference kind `sinusiod`"),
        "{msgs:?}"
    );
    assert_eq!(errs.0[4].help.as_deref(), Some("did you mean `sinusoid`?"));
    // Sorted by position.
    assert!(
        errs.iter()
            .zip(errs.iter().skip(1))
            .all(|(a, b)| a.span.start <= b.span.start)
    );
}

#[test]
fn references_and_scenario() {
    let text = two_link_with(
        "{ kind = \"sinusoid\", amplitude = 1.0, omega = 1.0 },\n]",
        "{ kind = \"point_to_point\", from = 0.0, to = 1.0, duration = 0.0, omega = 2.0 },\n]",
    );
    let errs = errors(&text);
    let msgs: Vec<&str> = errs.iter().map(|e| e.message.as_str()).collect();
    assert_eq!(msgs.len(), 2, "{errs}");
    assert!(
        msgs[0].contains("point-to-point `duration` must be positive"),
        "{msgs:?}"
    );
    assert!(
        msgs[1].contains("field `omega` does not belong"),
        "{msgs:?}"
    );

    let text = two_link_with("x1 = [0.5, 0.5]", "x1 = [0.5]").replacen(
        "duration = 10.0",
        "duration = -1.0",
        1,
    );
    let errs = errors(&text);
    assert_eq!(errs.len(), 2, "{errs}");
    assert!(
        errs.0[0]
            .message
            .contains("`scenario.duration` must be positive")
    );
    assert_eq!(errs.0[1].message, "`scenario.x1` has 1 entry, expected 2");
}

#[test]
fn name_and_nonfinite() {
    let text = two_link_with("name = \"two_link\"", "name = \"Two-Link\"");
    let e = only(&errors(&text)).clone();
    assert!(e.message.contains("is not an identifier"), "{e}");
    assert_eq!(e.help.as_deref(), Some("try `name = \"two_link\"`"));

    let text = two_link_with("a1 = 3.31", "a1 = nan");
    let e = only(&errors(&text)).clone();
    assert_eq!(e.message, "parameter `a1` is not a finite number");
}

#[test]
fn string_forms_map_to_exact_columns() {
    for (quoted, needle) in [
        ("'a2 + zz'", "zz'"),
        ("\"\"\"a2 + zz\"\"\"", "zz\"\"\""),
        ("\"\"\"\na2 + zz\"\"\"", "zz\"\"\""),
        ("'''a2 + zz'''", "zz'''"),
    ] {
        let text = two_link_with("[\"a2\"],", &format!("[{quoted}],"));
        let e = only(&errors(&text)).clone();
        assert_eq!(e.message, "unknown symbol `zz`", "{quoted}");
        assert_eq!(e.location(), pos_of(&text, needle), "{quoted}");
    }
}

#[test]
fn full_inertia_and_later_errors() {
    let text = two_link_with("[\"a2\"],", "[\"a2 + a3*cos(q2)\", \"a2\"],").replacen(
        "{ kind = \"sinusoid\", amplitude = 1.0, omega = 1.0 },\n]",
        "{ kind = \"point_to_point\", from = 0.0, to = 1.0, duration = 2.0 },\n]",
        1,
    );
    let m = parse_str("models/x.toml", &text).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(m.inertia_form, InertiaForm::Full);
    assert_eq!(
        m.scenario.reference[1],
        Reference::PointToPoint {
            from: 0.0,
            to: 1.0,
            start: 0.0,
            duration: 2.0
        }
    );
    // A later stage reports against the file through the model.
    let d21 = &m.inertia[1][0];
    let e = m
        .error(
            d21.span.clone(),
            "inertia matrix is not symmetric",
            "D21 differs from D12",
        )
        .with_secondary(m.inertia[0][1].span.clone(), "D12")
        .with_help("give the upper triangle only");
    assert_eq!(e.location(), pos_of(&text, "\"a2 + a3*cos(q2)\", \"a2\"]"));
    let shown = e.to_string();
    assert!(shown.contains("models/x.toml:"), "{shown}");
    assert!(shown.contains("D21 differs from D12"), "{shown}");
    assert!(
        shown.contains("= help: give the upper triangle only"),
        "{shown}"
    );
}

#[test]
fn parameters_are_expressions_of_earlier_parameters() {
    let text = two_link_with(
        "a5 = 45.366\n",
        "a5 = 45.366\nm1 = 2\nL1 = \"a1/2\"\nI1 = \"m1*L1^2/12\"\nhalf_turn = 'pi'\n",
    )
    .replacen(
        "{ kind = \"sinusoid\", amplitude = 1.0, omega = 1.0 },\n]",
        "{ kind = \"sinusoid\", amplitude = \"L1/L1\", omega = 1.0, phase = \"pi/2\", offset = \"-half_turn/4\" },\n]",
        1,
    )
    .replacen("q1 = [0.5, 0.5]", "q1 = [\"pi/6\", 0.5]", 1)
    .replacen("duration = 10.0", "duration = \"2*5\"", 1);
    let m = parse_str("models/x.toml", &text).unwrap_or_else(|e| panic!("{e}"));
    let names: Vec<&str> = m.parameters.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        ["a1", "a2", "a3", "a4", "a5", "m1", "L1", "I1", "half_turn"]
    );
    assert_eq!(m.parameter("L1"), Some(3.31 / 2.0));
    assert_eq!(
        m.parameter("I1"),
        Some(2.0 * (3.31f64 / 2.0).powf(2.0) / 12.0)
    );
    assert_eq!(m.parameter("half_turn"), Some(core::f64::consts::PI));
    assert_eq!(
        m.scenario.reference[1],
        Reference::Sinusoid {
            amplitude: 1.0,
            omega: 1.0,
            phase: core::f64::consts::FRAC_PI_2,
            offset: -core::f64::consts::PI / 4.0,
        }
    );
    assert_eq!(m.scenario.q1, [core::f64::consts::PI / 6.0, 0.5]);
    assert_eq!(m.scenario.duration, 10.0);
}

#[test]
fn parameter_expression_errors_point_at_the_use() {
    // A parameter below the one that uses it.
    let text = two_link_with("a1 = 3.31\n", "a1 = \"20*a3 + 0.11\"\n");
    let e = only(&errors(&text)).clone();
    assert_eq!(
        e.message,
        "parameter `a1` uses `a3`, which is defined below it"
    );
    assert_eq!(e.location(), pos_of(&text, "a3 + 0.11"));
    let (line, _) = pos_of(&text, "a3 = 0.16");
    assert_eq!(e.label, format!("`a3` is defined on line {line}"));
    assert_eq!(e.secondary[0].span.start, text.find("a3 = 0.16").unwrap());
    // A non-finite value: at the expression.
    let text = two_link_with("a4 = 2.274\n", "a4 = \"1/(a1 - 3.31)\"\n");
    let e = only(&errors(&text)).clone();
    assert_eq!(e.message, "parameter `a4` is not finite");
    assert_eq!(e.label, "evaluates to inf");
    assert_eq!(e.location(), pos_of(&text, "\"1/(a1"));
    // A parameter that failed does not cascade into the ones using it.
    let text = two_link_with("a2 = 0.116\n", "a2 = \"0.116 + zz\"\nb = \"2*a2\"\n");
    let e = only(&errors(&text)).clone();
    assert_eq!(e.message, "unknown symbol `zz`");
    // Not a joint variable, and a reference field is checked likewise.
    let text = two_link_with("a3 = 0.16\n", "a3 = \"q2\"\n");
    assert!(
        only(&errors(&text))
            .message
            .contains("parameter `a3` must be constant, but uses `q2`")
    );
    let text = two_link_with(
        "amplitude = 1.0, omega = 1.0 },\n]",
        "amplitude = 1.0, omega = \"ln(a1 - 3.31)\" },\n]",
    );
    let e = only(&errors(&text)).clone();
    assert!(e.message.contains("not finite"), "{e}");
    assert_eq!(e.message, "reference field `omega` is not finite");
    assert_eq!(e.location(), pos_of(&text, "\"ln(a1"));
}

mod never_panics {
    use super::*;
    use proptest::prelude::*;

    #[derive(Debug, Clone)]
    enum Edit {
        DeleteByte(usize),
        InsertByte(usize, u8),
        DeleteLine(usize),
        DuplicateLine(usize),
        SwapLines(usize, usize),
        InsertText(usize, &'static str),
    }

    const SNIPPETS: &[&str] = &[
        "\"",
        "'",
        "[",
        "]",
        "{",
        "}",
        "=",
        ",",
        "\n",
        "q3",
        "dq1",
        "(",
        ")",
        "*",
        "-",
        "1e999",
        "nan",
        "\"\"\"",
        "[x]",
        "é",
        "\\u00e9",
        "0",
        "-0.0",
        "inf",
        "joints = 0\n",
        "#",
    ];

    fn edit() -> impl Strategy<Value = Edit> {
        prop_oneof![
            any::<usize>().prop_map(Edit::DeleteByte),
            (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::InsertByte(i, b)),
            any::<usize>().prop_map(Edit::DeleteLine),
            any::<usize>().prop_map(Edit::DuplicateLine),
            (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::SwapLines(a, b)),
            (any::<usize>(), proptest::sample::select(SNIPPETS))
                .prop_map(|(i, s)| Edit::InsertText(i, s)),
        ]
    }

    fn apply(text: &mut Vec<u8>, e: &Edit) {
        let len = text.len().max(1);
        let mut lines: Vec<Vec<u8>> = text.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect();
        let nl = lines.len();
        match *e {
            Edit::DeleteByte(i) if !text.is_empty() => {
                text.remove(i % text.len());
            }
            Edit::InsertByte(i, b) => text.insert(i % len.min(text.len() + 1), b),
            Edit::DeleteLine(i) => {
                lines.remove(i % nl);
                *text = lines.join(&b'\n');
            }
            Edit::DuplicateLine(i) => {
                let l = lines[i % nl].clone();
                lines.insert(i % nl, l);
                *text = lines.join(&b'\n');
            }
            Edit::SwapLines(a, b) => {
                lines.swap(a % nl, b % nl);
                *text = lines.join(&b'\n');
            }
            Edit::InsertText(i, s) => {
                let at = i % (text.len() + 1);
                text.splice(at..at, s.bytes());
            }
            Edit::DeleteByte(_) => {}
        }
    }

    fn check(text: &str) {
        match parse_str("m.toml", text) {
            Ok(m) => {
                let _ = m.error(0..1, "x", "y").to_string();
            }
            Err(errs) => {
                assert!(!errs.is_empty());
                assert!(errs.len() <= diag::MAX_ERRORS);
                for e in &errs {
                    let _ = e.location();
                    let shown = e.to_string();
                    assert!(shown.starts_with("error: "), "{shown}");
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: 512,
            failure_persistence: None,
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x5EED_0003),
            ..ProptestConfig::default()
        })]

        #[test]
        fn arbitrary_strings(s in "\\PC{0,200}") {
            check(&s);
        }

        #[test]
        fn toml_like_strings(s in "[a-z_0-9\\[\\]{}=\", .\\n'+*()-]{0,300}") {
            check(&s);
        }

        #[test]
        fn mutated_two_link(edits in proptest::collection::vec(edit(), 1..8)) {
            let mut bytes = TWO_LINK.as_bytes().to_vec();
            for e in &edits {
                apply(&mut bytes, e);
            }
            check(&String::from_utf8_lossy(&bytes));
        }
    }
}
