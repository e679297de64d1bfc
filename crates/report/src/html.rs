//! A self-contained HTML page (no network: styles inline, figures inline SVG) for the demo
//! report.

use std::fmt::Write as _;

use crate::svg::escape;

/// An HTML page made of sections.
#[derive(Debug, Clone, Default)]
pub struct Page {
    title: String,
    intro: String,
    sections: Vec<(String, String, String)>,
}

const STYLE: &str = "\
body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;margin:0;color:#222;\
background:#f6f7f9}\
header{background:#00509b;color:white;padding:18px 32px}header h1{margin:0;font-size:24px}\
header p{margin:6px 0 0;opacity:.9}\
nav{padding:8px 32px;background:#e9edf3;font-size:14px}nav a{margin-right:16px;color:#00509b}\
main{padding:8px 32px 48px;max-width:1200px}\
section{background:white;border-radius:6px;padding:12px 24px 20px;margin:18px 0;\
box-shadow:0 1px 3px rgba(0,0,0,.08)}\
h2{font-size:19px;border-bottom:1px solid #ddd;padding-bottom:6px}h3{font-size:16px}\
table{border-collapse:collapse;font-size:13px;margin:8px 0}\
th,td{border:1px solid #d5d9e0;padding:4px 8px;text-align:right}\
th{background:#eef1f5}td:first-child,th:first-child{text-align:left}\
.fig{overflow-x:auto;margin:8px 0}.fig svg{max-width:100%;height:auto}\
.grid{display:grid;grid-template-columns:repeat(auto-fit,minmax(420px,1fr));gap:16px}\
pre{background:#f3f4f6;padding:10px;overflow-x:auto;font-size:12px}\
.note{color:#555;font-size:13px}code{background:#f0f1f3;padding:1px 4px;border-radius:3px}";

impl Page {
    /// A page with a title and an introduction (HTML).
    pub fn new(title: &str, intro_html: &str) -> Self {
        Self {
            title: title.to_string(),
            intro: intro_html.to_string(),
            sections: Vec::new(),
        }
    }

    /// Adds a section with an anchor id, a heading (text) and a body (HTML).
    pub fn section(&mut self, id: &str, heading: &str, body_html: String) {
        self.sections
            .push((id.to_string(), heading.to_string(), body_html));
    }

    /// The whole document.
    pub fn finish(&self) -> String {
        let mut s =
            String::from("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
        let _ = writeln!(
            s,
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
             <title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>",
            escape(&self.title)
        );
        let _ = writeln!(
            s,
            "<header><h1>{}</h1><p>{}</p></header>",
            escape(&self.title),
            self.intro
        );
        s.push_str("<nav>");
        for (id, h, _) in &self.sections {
            let _ = write!(s, "<a href=\"#{}\">{}</a>", escape(id), escape(h));
        }
        s.push_str("</nav>\n<main>\n");
        for (id, h, body) in &self.sections {
            let _ = writeln!(
                s,
                "<section id=\"{}\"><h2>{}</h2>\n{body}\n</section>",
                escape(id),
                escape(h)
            );
        }
        s.push_str("</main>\n</body>\n</html>\n");
        s
    }
}

/// An HTML table from a header and rows of cell text (escaped).
pub fn table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = String::from("<table><thead><tr>");
    for h in header {
        let _ = write!(s, "<th>{}</th>", escape(h));
    }
    s.push_str("</tr></thead><tbody>");
    for r in rows {
        s.push_str("<tr>");
        for c in r {
            let _ = write!(s, "<td>{}</td>", escape(c));
        }
        s.push_str("</tr>");
    }
    s.push_str("</tbody></table>");
    s
}

/// An SVG document as an inline figure (its XML prolog removed), with an optional caption.
pub fn figure(svg: &str, caption: &str) -> String {
    let body = svg
        .trim_start()
        .strip_prefix("<?xml")
        .and_then(|rest| rest.split_once("?>").map(|(_, b)| b))
        .unwrap_or(svg);
    let mut s = format!("<div class=\"fig\">{}", body.trim());
    if !caption.is_empty() {
        let _ = write!(s, "<p class=\"note\">{}</p>", escape(caption));
    }
    s.push_str("</div>");
    s
}

/// A paragraph of escaped text.
pub fn para(text: &str) -> String {
    format!("<p>{}</p>", escape(text))
}

/// Preformatted escaped text.
pub fn pre(text: &str) -> String {
    format!("<pre>{}</pre>", escape(text))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn page_is_self_contained() {
        let mut p = Page::new("Demo <1>", "intro");
        p.section(
            "a",
            "Plans & trees",
            table(&["x", "y"], &[vec!["1".into(), "<b>".into()]]),
        );
        p.section(
            "b",
            "Figure",
            figure("<?xml version=\"1.0\"?>\n<svg></svg>", "cap"),
        );
        let html = p.finish();
        assert!(html.starts_with("<!DOCTYPE html>"));
        assert!(html.contains("Demo &lt;1&gt;") && html.contains("&lt;b&gt;"));
        assert!(html.contains("<div class=\"fig\"><svg></svg>"));
        assert!(!html.contains("<?xml"));
        // No external resources.
        assert!(!html.contains("http://") && !html.contains("https://") && !html.contains("src="));
        assert!(html.contains("href=\"#a\""));
    }
}
