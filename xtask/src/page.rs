//! Generated sections of the docs pages: each command that writes a page replaces only the text
//! between its own markers and keeps the rest (the prose, another command's section).

/// `page` with `generated` (markers included) in place of the text between `start` and
/// `end`, or added at its end when it has no such markers.
pub fn splice(page: &str, start: &str, end: &str, generated: &str) -> String {
    match (page.find(start), page.find(end)) {
        (Some(a), Some(b)) if b > a => format!("{}{generated}{}", &page[..a], &page[b + end.len()..]),
        _ => format!("{}\n\n{generated}\n", page.trim_end()),
    }
}

/// The text between and with the markers `start` and `end` of `page`, if it has them.
pub fn section<'a>(page: &'a str, start: &str, end: &str) -> Option<&'a str> {
    let a = page.find(start)?;
    let b = page[a..].find(end)? + a;
    Some(&page[a..b + end.len()])
}
