//! `[parameters]`: named constants in file order, each a number or a
//! constant expression of `pi` and the parameters above it.

use std::collections::HashMap;

use toml::Spanned;

use super::super::diag::{FileSpan, SecondaryLabel};
use super::super::file::{self, RawEntry};
use super::entries::{identifiers, line_of};
use super::names::{is_identifier, reserved_reason, to_identifier};
use super::{HelpMut, MAX_JOINTS, Params, Scope, Validator};

impl Validator<'_> {
    /// `[parameters]` in file order. A value is a number or a constant
    /// expression of `pi` and the parameters above it.
    pub(super) fn parameters(&mut self, raw: Option<&Spanned<file::RawParameters>>) -> Params {
        let mut params = Params::default();
        let Some(raw) = raw else { return params };
        for (key, _) in &raw.get_ref().0 {
            let name = key.get_ref();
            if is_identifier(name, true) && reserved_reason(name).is_none() {
                params
                    .later
                    .entry(name.clone())
                    .or_insert_with(|| key.span());
            }
        }
        let mut seen: HashMap<&str, FileSpan> = HashMap::new();
        for (key, value) in &raw.get_ref().0 {
            let name = key.get_ref().as_str();
            if !is_identifier(name, true) {
                self.err(
                    key.span(),
                    format!("parameter name `{name}` is not an identifier"),
                    "expected [A-Za-z_][A-Za-z0-9_]*",
                )
                .with_help_mut(format!("try `{}`", to_identifier(name)));
                continue;
            }
            if let Some(why) = reserved_reason(name) {
                self.err(
                    key.span(),
                    format!("parameter name `{name}` is reserved"),
                    "reserved name",
                )
                .notes
                .push(format!("`{name}` cannot be a parameter: {why}"));
                continue;
            }
            if let Some(first) = seen.get(name) {
                let first = first.clone();
                self.err(
                    key.span(),
                    format!("parameter `{name}` is defined twice"),
                    "second definition",
                )
                .secondary
                .push(SecondaryLabel {
                    span: first,
                    message: "first defined here".to_owned(),
                });
                continue;
            }
            seen.insert(name, key.span());
            let v = self.parameter_value(name, value, &params);
            params.later.remove(name);
            params.names.push(name.to_owned());
            if let Some(v) = v {
                params.values.insert(name.to_owned(), v);
                params.ordered.push((name.to_owned(), v));
            }
        }
        params.later.clear();
        params
    }

    /// The value of parameter `name` (reported if it is not finite, or
    /// uses itself, a parameter below it or anything not constant).
    fn parameter_value(
        &mut self,
        name: &str,
        value: &Spanned<RawEntry>,
        params: &Params,
    ) -> Option<f64> {
        if let RawEntry::Number(x) = value.get_ref() {
            let x = *x;
            return self
                .finite(
                    &Spanned::new(value.span(), x),
                    &format!("parameter `{name}`"),
                )
                .then_some(x);
        }
        let src = self.parse_entry(value, name)?;
        let before = self.errors.len();
        for (used, span) in identifiers(&src.expr) {
            let Some(defined) = params.later.get(used) else {
                continue;
            };
            let at = src.file_span(span);
            if used == name {
                self.err(
                    at,
                    format!("parameter `{name}` uses itself"),
                    "a parameter cannot be defined by itself",
                )
                .with_help_mut(
                    "give a number or an expression of `pi` and the parameters above it".to_owned(),
                );
            } else {
                let line = line_of(self.source, defined.start);
                let defined = defined.clone();
                self.err(
                    at,
                    format!("parameter `{name}` uses `{used}`, which is defined below it"),
                    format!("`{used}` is defined on line {line}"),
                )
                .with_help_mut(format!(
                    "move `{used} = …` above `{name}`: a parameter may use only `pi` and the parameters above it (file order)"
                ))
                .secondary
                .push(SecondaryLabel {
                    span: defined,
                    message: format!("`{used}` is defined here"),
                });
            }
        }
        self.check_symbols(&src, name, Scope::Parameter, params, MAX_JOINTS);
        if self.errors.len() != before {
            return None;
        }
        let lookup = |n: &str| params.values.get(n).copied();
        let v = self.eval_const(&src, &lookup)?;
        if v.is_finite() {
            Some(v)
        } else {
            self.err(
                src.span.clone(),
                format!("parameter `{name}` is not finite"),
                format!("evaluates to {v}"),
            )
            .with_help_mut("a parameter it uses makes it divide by zero or overflow".to_owned());
            None
        }
    }
}
