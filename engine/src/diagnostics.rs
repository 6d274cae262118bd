//! Problems found in a graph file, with spans, rendered like compiler diagnostics.

use crate::syntax::{Span, line_col};

/// How bad a problem is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    /// The graph cannot run.
    Error,
    /// The graph runs, but something is probably not what the author meant.
    Warning,
}

/// One problem in a graph file.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostic {
    /// Error or warning.
    pub severity: Severity,
    /// Stable short code (`unknown-node-type`, `cycle`…), for scripts and docs.
    pub code: &'static str,
    /// One-line description.
    pub message: String,
    /// Where in the source.
    pub span: Span,
    /// Label under the underlined text (what was expected).
    pub label: String,
    /// A hint: "did you mean", the list of valid names…
    pub help: Option<String>,
    /// Other places that belong to the problem (the rest of a cycle, the first duplicate).
    pub related: Vec<(Span, String)>,
}

impl Diagnostic {
    /// An error at `span`.
    pub fn error(
        code: &'static str,
        message: impl Into<String>,
        span: Span,
        label: impl Into<String>,
    ) -> Self {
        Self {
            severity: Severity::Error,
            code,
            message: message.into(),
            span,
            label: label.into(),
            help: None,
            related: Vec::new(),
        }
    }
    /// A warning at `span`.
    pub fn warning(
        code: &'static str,
        message: impl Into<String>,
        span: Span,
        label: impl Into<String>,
    ) -> Self {
        Self {
            severity: Severity::Warning,
            ..Self::error(code, message, span, label)
        }
    }
    /// Adds a hint.
    pub fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
    /// Adds a "did you mean" hint when a suggestion exists.
    pub fn with_suggestion(self, suggestion: Option<String>) -> Self {
        match suggestion {
            Some(s) => self.with_help(format!("did you mean `{s}`?")),
            None => self,
        }
    }
    /// Adds a related location.
    pub fn with_related(mut self, span: Span, label: impl Into<String>) -> Self {
        self.related.push((span, label.into()));
        self
    }
    /// True for errors.
    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
    /// 1-based line and column of the start of the span.
    pub fn line_col(&self, src: &str) -> (usize, usize) {
        line_col(src, self.span.start)
    }
}

/// Renders diagnostics as a compiler would: file:line:column, the source line, the offending text
/// underlined, what was expected and a hint. `color` adds ANSI colours (for terminals).
pub fn render(diags: &[Diagnostic], file_name: &str, src: &str, color: bool) -> String {
    use ariadne::{Config, Label, Report, ReportKind, Source};
    let mut out = Vec::new();
    for d in diags {
        let (line, col) = d.line_col(src);
        let kind = match d.severity {
            Severity::Error => ReportKind::Error,
            Severity::Warning => ReportKind::Warning,
        };
        // ariadne works in char offsets by default; convert our byte spans.
        let to_chars = |s: &Span| {
            let a = char_index(src, s.start);
            let b = char_index(src, s.end.max(s.start + 1)).max(a + 1);
            a..b
        };
        let span = to_chars(&d.span);
        let mut report = Report::build(kind, (file_name, span.clone()))
            .with_config(Config::default().with_color(color).with_compact(false))
            .with_code(d.code)
            .with_message(format!("{} (at {file_name}:{line}:{col})", d.message))
            .with_label(Label::new((file_name, span)).with_message(&d.label));
        for (s, l) in &d.related {
            report = report.with_label(Label::new((file_name, to_chars(s))).with_message(l));
        }
        if let Some(h) = &d.help {
            report = report.with_help(h);
        }
        // Writing into a Vec cannot fail.
        let _ = report
            .finish()
            .write((file_name, Source::from(src)), &mut out);
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn char_index(src: &str, byte: usize) -> usize {
    let byte = byte.min(src.len());
    src.char_indices().take_while(|(i, _)| *i < byte).count()
}
