//! Where things are in a URDF's text, for errors that point into it: the
//! XML document (refused beyond a nesting depth that urdf-rs cannot read)
//! and the spans of its elements and attributes.

use std::collections::HashMap;

use super::super::diag::FileSpan;
use super::UrdfErrors;

/// The URDF's XML document; `None` (reported) if it is not well-formed or
/// nests deeper than [`MAX_XML_DEPTH`].
pub(super) fn parse_document<'input>(
    ux: &mut UrdfErrors,
    text: &'input str,
) -> Option<roxmltree::Document<'input>> {
    let doc = match roxmltree::Document::parse(text) {
        Ok(d) => d,
        Err(e) => {
            let pos = e.pos();
            let at = offset_of(text, pos.row, pos.col);
            let end = (at + 1).min(text.len());
            ux.push(
                at..end,
                format!("the URDF file is not well-formed XML: {e}"),
                "here",
            );
            return None;
        }
    };
    // urdf-rs recurses over the elements (a stack overflow at 10⁵ levels).
    if let Some(deep) = too_deep(&doc) {
        let r = deep.range();
        ux.push(
            r.start..(r.start + 1).min(text.len()),
            format!("the URDF file nests elements more than {MAX_XML_DEPTH} levels deep"),
            "this element is too deep",
        );
        return None;
    }
    Some(doc)
}

/// Byte offset of a 1-based row/column (columns in characters).
fn offset_of(text: &str, row: u32, col: u32) -> usize {
    let mut offset = 0;
    for (i, line) in text.split_inclusive('\n').enumerate() {
        if i + 1 == row as usize {
            let col = (col as usize).saturating_sub(1);
            return offset + line.char_indices().nth(col).map_or(line.len(), |(b, _)| b);
        }
        offset += line.len();
    }
    text.len()
}

/// Where things are in the URDF text: the top-level `<link>` and `<joint>`
/// elements by name (the first of each name, as urdf-rs reads them).
pub(super) struct Positions<'a, 'input> {
    links: HashMap<&'a str, roxmltree::Node<'a, 'input>>,
    joints: HashMap<&'a str, roxmltree::Node<'a, 'input>>,
}

impl<'a, 'input> Positions<'a, 'input> {
    pub(super) fn new(doc: &'a roxmltree::Document<'input>) -> Self {
        let mut links = HashMap::new();
        let mut joints = HashMap::new();
        for c in doc.root_element().children().filter(|c| c.is_element()) {
            let Some(name) = c.attribute("name") else {
                continue;
            };
            if c.has_tag_name("link") {
                links.entry(name).or_insert(c);
            } else if c.has_tag_name("joint") {
                joints.entry(name).or_insert(c);
            }
        }
        Positions { links, joints }
    }

    fn element(&self, tag: &str, name: &str) -> Option<roxmltree::Node<'a, 'input>> {
        match tag {
            "link" => self.links.get(name).copied(),
            _ => self.joints.get(name).copied(),
        }
    }

    /// The span of `<tag name=…>`'s name value (or of its start tag).
    pub(super) fn of(&self, tag: &str, name: &str) -> FileSpan {
        match self.element(tag, name) {
            Some(e) => match e.attribute_node("name") {
                Some(a) => a.range_value(),
                None => e.range().start..e.range().start + 1,
            },
            None => 0..0,
        }
    }

    /// The span of attribute `attr` of the first `path` descendant of the
    /// element (e.g. `inertial/mass` `value`), else of the element.
    pub(super) fn attr(&self, tag: &str, name: &str, path: &[&str], attr: &str) -> FileSpan {
        let Some(mut e) = self.element(tag, name) else {
            return 0..0;
        };
        for p in path {
            match e.children().find(|c| c.has_tag_name(*p)) {
                Some(c) => e = c,
                None => return self.of(tag, name),
            }
        }
        match e.attribute_node(attr) {
            Some(a) => a.range_value(),
            None => e.range().start..e.range().start + 1,
        }
    }

    /// Whether joint `name`'s `<limit>` writes attribute `attr` (urdf-rs
    /// reads a missing `lower`, `upper` or `effort` as 0).
    pub(super) fn has_limit(&self, name: &str, attr: &str) -> bool {
        self.element("joint", name).is_some_and(|e| {
            e.children()
                .find(|c| c.has_tag_name("limit"))
                .is_some_and(|l| l.attribute(attr).is_some())
        })
    }
}

/// Deepest element nesting a URDF may have (real ones nest about 5 deep).
const MAX_XML_DEPTH: usize = 256;

/// The first element nested deeper than [`MAX_XML_DEPTH`], if any (an
/// explicit stack, no recursion).
fn too_deep<'a, 'input>(
    doc: &'a roxmltree::Document<'input>,
) -> Option<roxmltree::Node<'a, 'input>> {
    let mut stack = vec![(doc.root(), 0usize)];
    while let Some((node, depth)) = stack.pop() {
        if depth > MAX_XML_DEPTH {
            return Some(node);
        }
        stack.extend(
            node.children()
                .filter(|c| c.is_element())
                .map(|c| (c, depth + 1)),
        );
    }
    None
}
