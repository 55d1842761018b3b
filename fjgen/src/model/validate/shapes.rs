//! Shapes: vectors of one entry per joint, the inertia matrix as a full
//! matrix or its upper triangle, full matrices (C), and the positive
//! constant diagonals K, J, B.

use toml::Spanned;

use super::super::file::RawMatrix;
use super::super::{ConstExpr, InertiaForm, SrcExpr};
use super::{HelpMut, Params, Validator};

impl Validator<'_> {
    /// Evaluates constant entries and reports any that are not > 0.
    pub(super) fn positive_constants(
        &mut self,
        entries: Vec<Option<SrcExpr>>,
        field: &str,
        symbol: &str,
        params: &Params,
    ) -> Vec<Option<ConstExpr>> {
        let lookup = |name: &str| params.values.get(name).copied();
        let mut out = Vec::with_capacity(entries.len());
        for (i, src) in entries.into_iter().enumerate() {
            let Some(src) = src else {
                out.push(None);
                continue;
            };
            let Some(value) = self.eval_const(&src, &lookup) else {
                out.push(None);
                continue;
            };
            let what = format!("`{field}` entry {} ({symbol}{})", i + 1, i + 1);
            if !value.is_finite() {
                self.err(
                    src.span.clone(),
                    format!("{what} is not finite"),
                    format!("evaluates to {value}"),
                );
                out.push(None);
            } else if value <= 0.0 {
                let label = if src.is_number() {
                    format!("found {value}")
                } else {
                    format!("evaluates to {value}")
                };
                self.err(src.span.clone(), format!("{what} must be positive"), label)
                    .with_help_mut(format!(
                        "{symbol} is a diagonal of physical constants, each > 0"
                    ));
                out.push(None);
            } else {
                out.push(Some(ConstExpr { src, value }));
            }
        }
        out
    }

    pub(in crate::model) fn vector_len<T>(
        &mut self,
        raw: &Spanned<Vec<impl Sized>>,
        entries: Vec<Option<T>>,
        n: usize,
        field: &str,
    ) -> Option<Vec<T>> {
        let len = raw.get_ref().len();
        if len != n {
            self.err(
                raw.span(),
                format!(
                    "`{field}` has {len} entr{}, expected {n}",
                    if len == 1 { "y" } else { "ies" }
                ),
                format!("expected {n} (one per joint)"),
            );
            return None;
        }
        entries.into_iter().collect()
    }

    pub(super) fn inertia_shape(
        &mut self,
        raw: &RawMatrix,
        rows: Vec<Vec<Option<SrcExpr>>>,
        n: usize,
    ) -> Option<(Vec<Vec<SrcExpr>>, InertiaForm)> {
        let lens: Vec<usize> = raw.get_ref().iter().map(|r| r.get_ref().len()).collect();
        if lens.len() != n {
            self.err(
                raw.span(),
                format!(
                    "`inertia` has {} row{}, expected {n}",
                    lens.len(),
                    if lens.len() == 1 { "" } else { "s" }
                ),
                format!("expected {n} rows (one per joint)"),
            )
            .notes
            .push(shape_note(n));
            return None;
        }
        let full = lens.iter().all(|&l| l == n);
        let upper = lens.iter().enumerate().all(|(i, &l)| l == n - i);
        if !full && !upper {
            // Guess the intended form: a second row of n − 1 or a last row
            // of one entry means an upper triangle.
            let guess_upper =
                lens.get(1).is_some_and(|&l| l == n - 1) || (n > 1 && lens.last() == Some(&1));
            let (i, want) = lens
                .iter()
                .enumerate()
                .find_map(|(i, &l)| {
                    let want = if guess_upper { n - i } else { n };
                    (l != want).then_some((i, want))
                })
                .unwrap_or((0, n));
            let form = if guess_upper {
                "upper triangle"
            } else {
                "full matrix"
            };
            let found = lens
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ");
            self.err(
                raw.get_ref()[i].span(),
                format!("`inertia` is neither a full {n}×{n} matrix nor its upper triangle"),
                format!(
                    "row {} has {} entr{}, expected {want} ({form})",
                    i + 1,
                    lens[i],
                    if lens[i] == 1 { "y" } else { "ies" }
                ),
            )
            .notes
            .extend([format!("found rows of lengths {found}"), shape_note(n)]);
            return None;
        }
        let rows: Vec<Vec<SrcExpr>> = rows
            .into_iter()
            .map(|r| r.into_iter().collect::<Option<Vec<_>>>())
            .collect::<Option<Vec<_>>>()?;
        if full {
            return Some((rows, InertiaForm::Full));
        }
        // Upper triangle: row i holds D[i][i..n].
        let mut d: Vec<Vec<Option<SrcExpr>>> = vec![vec![None; n]; n];
        for (i, row) in rows.into_iter().enumerate() {
            for (k, e) in row.into_iter().enumerate() {
                let j = i + k;
                if j != i {
                    d[j][i] = Some(e.clone());
                }
                d[i][j] = Some(e);
            }
        }
        let d = d
            .into_iter()
            .map(|r| r.into_iter().collect::<Option<Vec<_>>>())
            .collect::<Option<Vec<_>>>()?;
        Some((d, InertiaForm::UpperTriangle))
    }

    pub(super) fn full_shape(
        &mut self,
        raw: &RawMatrix,
        rows: Vec<Vec<Option<SrcExpr>>>,
        n: usize,
        field: &str,
    ) -> Option<Vec<Vec<SrcExpr>>> {
        let lens: Vec<usize> = raw.get_ref().iter().map(|r| r.get_ref().len()).collect();
        if lens.len() != n {
            self.err(
                raw.span(),
                format!(
                    "`{field}` has {} row{}, expected {n}",
                    lens.len(),
                    if lens.len() == 1 { "" } else { "s" }
                ),
                format!("expected a full {n}×{n} matrix: {n} rows of {n}"),
            );
            return None;
        }
        let mut ok = true;
        for (i, &l) in lens.iter().enumerate() {
            if l != n {
                ok = false;
                self.err(
                    raw.get_ref()[i].span(),
                    format!(
                        "row {} of `{field}` has {l} entr{}, expected {n}",
                        i + 1,
                        if l == 1 { "y" } else { "ies" }
                    ),
                    format!("expected {n} entries (a full {n}×{n} matrix)"),
                );
            }
        }
        if !ok {
            return None;
        }
        rows.into_iter()
            .map(|r| r.into_iter().collect::<Option<Vec<_>>>())
            .collect()
    }
}

fn shape_note(n: usize) -> String {
    let full = vec![n.to_string(); n].join(", ");
    let tri = (1..=n)
        .rev()
        .map(|l| l.to_string())
        .collect::<Vec<_>>()
        .join(", ");
    format!(
        "give {n} rows of lengths {full} (full matrix), or {tri} (upper triangle: row i lists D[i][i..{n}])"
    )
}
