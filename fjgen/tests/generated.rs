//! The emitted modules: pinned by insta snapshots, deterministic, and
//! showing ∂α2/∂x1 = −k1·I in the code itself.

use std::path::Path;

use fjgen::generate::{Options, generate_file};

fn generate(model: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../models")
        .join(format!("{model}.toml"));
    match generate_file(&path, &Options::default()) {
        Ok(g) => g.code,
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn one_link_module_snapshot() {
    insta::assert_snapshot!("one_link_module", generate("one_link"));
}

#[test]
fn two_link_module_snapshot() {
    insta::assert_snapshot!("two_link_module", generate("two_link"));
}

#[test]
fn generating_twice_gives_identical_bytes() {
    for m in ["one_link", "two_link"] {
        assert_eq!(generate(m).as_bytes(), generate(m).as_bytes(), "{m}");
    }
}

/// The contract: x1 enters α2 only through z1, so ∂α2/∂x1 = −k1 I exactly,
/// (−diag(k1) with per-joint gains), and the generator finds it
/// symbolically.
#[test]
fn dalpha2_dx1_is_visibly_minus_k1_identity() {
    let code = generate("two_link");
    let body = code
        .split("pub fn dalpha2_dx1")
        .nth(1)
        .expect("dalpha2_dx1 is emitted");
    let body = &body[..body.find("\n}\n").expect("end of function")];
    let compact: String = body.chars().filter(|c| !c.is_whitespace()).collect();
    assert!(
        compact.contains("[[-gains.k1[0],T::from(0.0)],[T::from(0.0),-gains.k1[1]]]"),
        "{body}"
    );
    let code = generate("one_link");
    let body = code
        .split("pub fn dalpha2_dx1")
        .nth(1)
        .expect("dalpha2_dx1 is emitted");
    let body = &body[..body.find("\n}\n").expect("end of function")];
    let compact: String = body.chars().filter(|c| !c.is_whitespace()).collect();
    assert!(compact.contains("[[-gains.k1[0]]]"), "{body}");
}

/// The fast control path reads no Jacobian: it calls nothing else and has
/// fewer operations than the explicit partials of α2 alone.
#[test]
fn control_path_forms_no_jacobian() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/two_link.toml");
    let g = generate_file(&path, &Options::default()).expect("generates");
    let ops = |name: &str| {
        g.functions
            .iter()
            .find(|f| f.0 == name)
            .map(|f| f.2.total())
            .expect(name)
    };
    let partials2: usize = g
        .functions
        .iter()
        .filter(|f| f.0.starts_with("dalpha2_"))
        .map(|f| f.2.total())
        .sum();
    assert!(
        ops("control") < partials2,
        "control {} vs explicit ∂α2 partials {partials2}",
        ops("control")
    );
}

/// A `[drive]` table becomes `DRIVE = Some(..)` with every value written
/// out (one friction entry per joint); without one, `DRIVE = None`.
#[test]
fn drive_table_is_emitted_as_the_drive_const() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/one_link.toml");
    let text = std::fs::read_to_string(&path).expect("one_link.toml");
    assert!(!text.contains("[drive]"), "the shipped model has no drive");
    let without = generate("one_link");
    assert!(
        without.contains("pub const DRIVE: Option<fjcore::Drive<[f64; N]>> = None;"),
        "{without}"
    );
    let text = text.replacen(
        "[scenario]",
        "[drive]\ndelay = 1.0\nmotor_coulomb = 0.5\nlink_viscous = [\"pi/4\"]\n\n[scenario]",
        1,
    );
    let emit = || {
        let mut p = fjgen::generate::Pipeline::from_str("models/one_link.toml", &text)
            .unwrap_or_else(|e| panic!("{e}"));
        p.emit(&Options::default())
            .unwrap_or_else(|e| panic!("{e}"))
            .code
    };
    let code = emit();
    assert_eq!(code, emit(), "deterministic");
    let at = code.find("pub const DRIVE").expect("DRIVE");
    let item = &code[at..at + code[at..].find(";\n").expect("end of item")];
    let compact: String = item.chars().filter(|c| !c.is_whitespace()).collect();
    assert_eq!(
        compact,
        "pubconstDRIVE:Option<fjcore::Drive<[f64;N]>>=Some(fjcore::Drive{delay:1.0,\
         measurement_delay:0.0,motor_coulomb:[0.5],link_coulomb:[0.0],\
         link_viscous:[core::f64::consts::FRAC_PI_4],friction_velocity:0.001,})",
        "{item}"
    );
    // Everything else is as without the table.
    let strip = |c: &str| {
        let at = c.find("/// The real drive's").expect("DRIVE's doc");
        let end = at + c[at..].find(";\n").expect("end") + 2;
        format!("{}{}", &c[..at], &c[end..])
    };
    assert_eq!(strip(&code), strip(&without));
}
