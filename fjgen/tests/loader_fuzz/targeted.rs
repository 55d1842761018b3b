//! Targeted generators: deep nesting, huge numbers, enormous shapes,
//! long identifiers and long files.

use super::*;

// ---------------------------------------------------------------------------
// Targeted generators.

/// `base` with its `k`-th (mod count) double-quoted string replaced by the
/// TOML string literal of `e`.
pub(crate) fn with_expression(base: &str, k: usize, e: &str) -> String {
    let (_, strings) = tokens(base);
    let escaped = toml_string(e);
    match strings.get(k % strings.len().max(1)) {
        Some(r) => format!(
            "{}{}{}",
            &base[..r.start - 1],
            escaped,
            &base[(r.end + 1).min(base.len())..]
        ),
        None => base.to_owned(),
    }
}

/// `base` with its `k`-th number replaced by `v` (any TOML text).
pub(crate) fn with_number(base: &str, k: usize, v: &str) -> String {
    let (numbers, _) = tokens(base);
    match numbers.get(k % numbers.len().max(1)) {
        Some(r) => format!("{}{v}{}", &base[..r.start], &base[r.end..]),
        None => base.to_owned(),
    }
}

/// `base` with `extra` inserted before its `k`-th (mod count) line.
pub(crate) fn with_line(base: &str, k: usize, extra: &str) -> String {
    let lines: Vec<&str> = base.split('\n').collect();
    let at = k % (lines.len() + 1);
    let mut out = String::with_capacity(base.len() + extra.len() + 1);
    for (i, l) in lines.iter().enumerate() {
        if i == at {
            out.push_str(extra);
            out.push('\n');
        }
        out.push_str(l);
        out.push('\n');
    }
    if at == lines.len() {
        out.push_str(extra);
    }
    out
}

/// A size between 10^lo and 10^hi, log-uniform.
pub(crate) fn log_size(lo: u32, hi: u32) -> impl Strategy<Value = usize> {
    (f64::from(lo)..f64::from(hi)).prop_map(|e| 10f64.powf(e) as usize)
}

/// Expressions nested `depth` deep in one of several ways.
pub(crate) fn deep_expression() -> impl Strategy<Value = String> {
    (
        0usize..7,
        log_size(2, 6),
        select(&["q1", "a1", "1", ""][..]),
    )
        .prop_map(|(how, depth, leaf)| match how {
            0 => format!("{}{leaf}{}", "(".repeat(depth), ")".repeat(depth)),
            1 => format!("{}{leaf}", "-".repeat(depth)),
            2 => format!("{}{leaf}", "-+".repeat(depth / 2)),
            3 => format!("{}{leaf}{}", "sin(".repeat(depth), ")".repeat(depth)),
            4 => format!("{}{leaf}", "q1^".repeat(depth)),
            5 => format!("{}{leaf}{}", "(-".repeat(depth / 2), ")".repeat(depth / 2)),
            // Unbalanced: opened and never closed.
            _ => format!("{}{leaf}", "(".repeat(depth)),
        })
}

/// TOML nested `depth` deep: arrays, inline tables, dotted keys, headers.
pub(crate) fn deep_toml() -> impl Strategy<Value = String> {
    (0usize..8, log_size(1, 6)).prop_map(|(how, depth)| match how {
        0 => format!("x = {}1{}", "[".repeat(depth), "]".repeat(depth)),
        1 => format!("x = {}1{}", "{a=".repeat(depth), "}".repeat(depth)),
        2 => format!(
            "x = {}1{}",
            "[{a=".repeat(depth / 2),
            "}]".repeat(depth / 2)
        ),
        3 => format!("{}a = 1", "a.".repeat(depth)),
        4 => format!("[{}a]", "a.".repeat(depth)),
        5 => format!("[[{}a]]", "a.".repeat(depth)),
        // The matrix itself nested too deep, and unclosed.
        6 => format!("inertia = {}\"a1\"{}", "[".repeat(depth), "]".repeat(depth)),
        _ => format!("x = {}", "[".repeat(depth)),
    })
}

/// Huge exponents and numeric literals in expressions.
pub(crate) fn huge_number_expression() -> impl Strategy<Value = String> {
    let base = select(
        &[
            "q1",
            "q2",
            "a1",
            "(q1+1)",
            "(q1+q2+1)",
            "sin(q1)",
            "2",
            "10",
            "0.5",
            "(-1)",
            "0",
            "(a1+a2)",
            "exp(q1)",
        ][..],
    );
    let exponent = select(
        &[
            "1e308",
            "99999999",
            "100000",
            "1e6",
            "1000001",
            "-1e308",
            "0.5",
            "(2^20)",
            "1e-308",
            "1e400",
            "(1e300*1e300)",
            "(1/0)",
            "(0/0)",
            "1e5",
            "2^2^2^2^2",
            "-100000",
            "q1",
            "1024",
            "1023.9",
            "(-1e6)",
        ][..],
    );
    let literal = prop_oneof![
        (1usize..100_000).prop_map(|n| format!("1{}", "0".repeat(n))),
        (1usize..100_000).prop_map(|n| format!("0.{}1", "0".repeat(n))),
        (1usize..40).prop_map(|n| format!("1e{}", "9".repeat(n))),
        (1usize..40).prop_map(|n| format!("1e-{}", "9".repeat(n))),
        select(
            &[
                "1e308",
                "1.7976931348623157e308",
                "1.8e308",
                "4.9e-324",
                "1e",
                "1e+",
                "0x10"
            ][..]
        )
        .prop_map(str::to_owned),
    ];
    let power = (base, exponent, 1usize..4).prop_map(|(b, e, nest)| {
        let mut s = format!("{b}^{e}");
        for _ in 1..nest {
            s = format!("({s})^{e}");
        }
        s
    });
    let part = prop_oneof![3 => power, 1 => literal];
    (
        proptest::collection::vec(part, 1..4),
        select(&[" + ", " * ", " / ", " - "][..]),
    )
        .prop_map(|(parts, op)| parts.join(op))
}

/// Huge numbers where the file expects plain TOML numbers.
pub(crate) fn huge_toml_number() -> impl Strategy<Value = String> {
    prop_oneof![
        select(
            &[
                "1000000000",
                "99999999999999999999999999",
                "-1",
                "9223372036854775807",
                "9223372036854775808",
                "-9223372036854775809",
                "1e999",
                "-1e999",
                "1e308",
                "0x7fffffffffffffff",
                "0o777",
                "0b1",
                "inf",
                "nan",
                "-inf",
                "1_000_000_000",
                "4.9e-324",
                "1e-400",
                "+0",
                "-0",
            ][..]
        )
        .prop_map(str::to_owned),
        (1usize..1_000_000).prop_map(|n| "9".repeat(n)),
        (1usize..100_000).prop_map(|n| format!("1.{}e308", "9".repeat(n))),
    ]
}

/// A `rows`×`cols` matrix of `entry`.
pub(crate) fn matrix_text(rows: usize, cols: usize, entry: &str) -> String {
    let mut out = String::with_capacity(rows * cols * (entry.len() + 2) + 2 * rows + 2);
    out.push('[');
    for r in 0..rows {
        out.push_str(if r == 0 { "[" } else { ",\n[" });
        for c in 0..cols {
            if c > 0 {
                out.push_str(", ");
            }
            out.push_str(entry);
        }
        out.push(']');
    }
    out.push(']');
    out
}

/// Enormous shapes: matrices with up to 2·10⁶ entries, long vectors,
/// many parameters, huge joint counts.
pub(crate) fn enormous_shape() -> impl Strategy<Value = String> {
    let dims = select(&[1usize, 2, 3, 7, 8, 100, 1000, 10_000][..]);
    let entry = select(&["0", "1.5", "\"a1\"", "\"q1*q2\"", "[]", "\"\""][..]);
    prop_oneof![
        (dims.clone(), dims.clone(), entry.clone())
            .prop_filter("at most 2e6 entries", |(r, c, _)| r * c <= 2_000_000)
            .prop_map(|(r, c, e)| {
                let d = matrix_text(r, c, e);
                TWO_LINK.replacen("inertia = [", &format!("inertia = {d}\ninertia_was = ["), 1)
            }),
        (dims.clone(), entry.clone()).prop_map(|(c, e)| {
            let g = format!("[{}]", vec![e; c].join(", "));
            TWO_LINK.replacen("gravity = [", &format!("gravity = {g}\ngravity_was = ["), 1)
        }),
        (dims.clone(), dims, entry)
            .prop_filter("at most 2e6 entries", |(r, c, _)| r * c <= 2_000_000)
            .prop_map(|(r, c, e)| {
                let m = matrix_text(r, c, e);
                TWO_LINK.replacen(
                    "coriolis = [",
                    &format!("coriolis = {m}\ncoriolis_was = ["),
                    1,
                )
            }),
        log_size(2, 5).prop_map(|n| {
            let params: String = (0..n).map(|i| format!("p{i} = {i}.5\n")).collect();
            TWO_LINK.replacen("[parameters]", &format!("[parameters]\n{params}"), 1)
        }),
        (huge_toml_number(), any::<usize>()).prop_map(|(v, k)| {
            // joints, or any other number of the file.
            if k % 3 == 0 {
                TWO_LINK.replacen("joints = 2", &format!("joints = {v}"), 1)
            } else {
                with_number(TWO_LINK, k, &v)
            }
        }),
    ]
}

/// A name of `len` characters from one of several alphabets.
pub(crate) fn long_name() -> impl Strategy<Value = String> {
    (
        log_size(2, 6),
        select(&["a", "a1_", "é", "Z", "_", "9"][..]),
    )
        .prop_map(|(len, unit)| {
            let mut s = unit.repeat(len / unit.chars().count() + 1);
            s.truncate(s.char_indices().nth(len).map_or(s.len(), |(i, _)| i));
            s
        })
}

/// Long identifiers everywhere a name can go.
pub(crate) fn long_identifier() -> impl Strategy<Value = String> {
    (long_name(), 0usize..8, any::<usize>()).prop_map(|(name, place, k)| match place {
        0 => format!("{name} = 1\n{TWO_LINK}"),
        1 => TWO_LINK.replacen("[parameters]", &format!("[parameters]\n{name} = 1.0"), 1),
        2 => with_expression(TWO_LINK, k, &format!("{name} + q1")),
        3 => TWO_LINK.replacen(
            "name = \"two_link\"",
            &format!("name = {}", toml_string(&name)),
            1,
        ),
        4 => format!("{TWO_LINK}\n[{name}]\nx = 1\n"),
        5 => TWO_LINK.replacen("kind = \"", &format!("kind = \"{name}"), 1),
        6 => TWO_LINK.replacen("[gains]", &format!("[gains]\n\"{name}\" = 1"), 1),
        _ => with_expression(TWO_LINK, k, &format!("{name}(q1)")),
    })
}

/// Long files: 10–50 MB of comments, blank lines, keys, tables or one
/// string, around a valid model (or just under the size limit).
pub(crate) fn long_file() -> impl Strategy<Value = String> {
    (0usize..6, 10usize..=50, any::<bool>()).prop_map(|(how, mb, just_under)| {
        let size = if just_under {
            fjgen::model::diag::MAX_FILE_LEN - TWO_LINK.len() - 64
        } else {
            mb << 20
        };
        let filler = match how {
            0 => format!("# {}\n", "x".repeat(size)),
            1 => "\n".repeat(size),
            2 => "# comment line\n".repeat(size / 15),
            3 => "[extra]\nx = 1\n".repeat(size / 15),
            4 => format!("big = \"{}\"\n", "y".repeat(size)),
            _ => format!("big = [{}]\n", "0,".repeat(size / 2)),
        };
        format!("{filler}{TWO_LINK}")
    })
}
