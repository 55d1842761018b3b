//! Raw bytes: damaged and random bytes, and damaged URDF files.

use super::*;

/// Byte-level damage: NUL, control characters, invalid UTF-8, BOMs.
#[derive(Debug, Clone)]
pub(crate) enum ByteEdit {
    Insert(usize, Vec<u8>),
    Replace(usize, u8),
    Truncate(usize),
}

/// Bytes a text editor or a broken encoder might leave in a file.
pub(crate) const NASTY: &[&[u8]] = &[
    b"\0",
    b"\x01",
    b"\x07",
    b"\x1b[31m",
    b"\x7f",
    b"\r",
    b"\x0c",
    b"\xff",
    b"\xfe\xff",
    b"\xc0\x80",
    b"\x80",
    b"\xe2\x82",
    b"\xed\xa0\x80",
    b"\xf4\x90\x80\x80",
    b"\xef\xbb\xbf",
    b"\xc3\xa9",
    b"\xe2\x80\xae",
];

pub(crate) fn byte_edit() -> impl Strategy<Value = ByteEdit> {
    let nasty = select(NASTY).prop_map(<[u8]>::to_vec);
    prop_oneof![
        3 => (any::<usize>(), nasty).prop_map(|(i, b)| ByteEdit::Insert(i, b)),
        1 => (any::<usize>(), proptest::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(i, b)| ByteEdit::Insert(i, b)),
        2 => (any::<usize>(), any::<u8>()).prop_map(|(i, b)| ByteEdit::Replace(i, b)),
        1 => any::<usize>().prop_map(ByteEdit::Truncate),
    ]
}

pub(crate) fn apply_bytes(mut bytes: Vec<u8>, edits: &[ByteEdit]) -> Vec<u8> {
    for e in edits {
        let n = bytes.len().max(1);
        match e {
            ByteEdit::Insert(i, b) => {
                let at = i % (bytes.len() + 1);
                bytes.splice(at..at, b.iter().copied());
            }
            ByteEdit::Replace(i, b) => {
                if !bytes.is_empty() {
                    bytes[i % n] = *b;
                }
            }
            ByteEdit::Truncate(i) => bytes.truncate(i % n),
        }
    }
    bytes
}

pub(crate) fn damaged_bytes(base: &'static str) -> impl Strategy<Value = Vec<u8>> {
    proptest::collection::vec(byte_edit(), 1..5)
        .prop_map(move |edits| apply_bytes(base.as_bytes().to_vec(), &edits))
}

/// The URDF model's URDF, damaged: bytes, lines, numbers, deep XML.
pub(crate) fn damaged_urdf() -> impl Strategy<Value = Vec<u8>> {
    let line_edit = (any::<usize>(), any::<usize>(), 0usize..3).prop_map(|(a, b, how)| {
        let mut lines: Vec<&str> = PANDA_URDF.split('\n').collect();
        let n = lines.len();
        match how {
            0 => {
                lines.remove(a % n);
            }
            1 => lines.insert(a % n, lines[b % n]),
            _ => lines.swap(a % n, b % n),
        }
        lines.join("\n").into_bytes()
    });
    let number = (
        any::<usize>(),
        select(
            &[
                "nan", "inf", "-1", "0", "1e308", "1e999", "", "1 2 3 4", "x", "0 0 0",
            ][..],
        ),
    )
        .prop_map(|(k, v)| with_number(PANDA_URDF, k, v).into_bytes());
    let deep = (log_size(1, 6), any::<usize>()).prop_map(|(depth, k)| {
        let nest = format!("{}{}", "<a>".repeat(depth), "</a>".repeat(depth));
        with_line(PANDA_URDF, k, &nest).into_bytes()
    });
    let entities = any::<usize>().prop_map(|k| {
        let dtd = "<!DOCTYPE robot [<!ENTITY a \"aaaaaaaaaa\"><!ENTITY b \"&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;\"><!ENTITY c \"&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;\"><!ENTITY d \"&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;\">]>";
        let text = PANDA_URDF.replacen("<robot", &format!("{dtd}\n<robot"), 1);
        with_line(&text, k, "<link name=\"&d;\"/>").into_bytes()
    });
    let long_attr = (log_size(2, 6), any::<usize>()).prop_map(|(len, k)| {
        with_line(
            PANDA_URDF,
            k,
            &format!("<link name=\"{}\"/>", "n".repeat(len)),
        )
        .into_bytes()
    });
    let bytes = proptest::collection::vec(byte_edit(), 1..4)
        .prop_map(|edits| apply_bytes(PANDA_URDF.as_bytes().to_vec(), &edits));
    prop_oneof![2 => bytes, 2 => line_edit, 2 => number, 1 => deep, 1 => entities, 1 => long_attr]
}

/// The URDF model, naming `u.urdf` (and sometimes damaged itself).
pub(crate) fn urdf_model() -> impl Strategy<Value = String> {
    let model = PANDA_URDF_MODEL.replacen("file = \"panda.urdf\"", "file = \"u.urdf\"", 1);
    prop_oneof![
        9 => Just(model.clone()),
        1 => (any::<usize>(), expression()).prop_map(move |(k, e)| with_expression(&model, k, &e)),
    ]
}
