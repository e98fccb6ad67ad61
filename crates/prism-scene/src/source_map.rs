//! Byte offsets in a text file → the line and column a person would count.

/// Where each line of a text starts, for turning byte offsets (as TOML spans give them)
/// into 1-based line and column numbers.
#[derive(Clone, Debug)]
pub struct LineIndex<'a> {
    text: &'a str,
    /// Byte offset of the first character of every line; `line_starts[0] == 0`.
    line_starts: Vec<usize>,
}

impl<'a> LineIndex<'a> {
    /// Indexes `text`. Lines end at `\n` (a `\r` before it belongs to the line break).
    pub fn new(text: &'a str) -> Self {
        let line_starts = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect();
        Self { text, line_starts }
    }

    /// The 1-based `(line, column)` of byte `offset`; the column counts characters (Unicode
    /// scalar values), not bytes. Offsets past the end point just after the last character;
    /// an offset inside a multi-byte character counts as that character.
    pub fn locate(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        // The last line start at or before `offset`; `line_starts[0] == 0` makes this ≥ 1.
        let line = self.line_starts.partition_point(|&s| s <= offset);
        let start = self.line_starts[line - 1];
        let column = self
            .text
            .get(start..)
            .unwrap_or("")
            .char_indices()
            .take_while(|&(i, c)| start + i + c.len_utf8() <= offset)
            .count()
            + 1;
        (line, column)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_character_is_line_1_column_1() {
        assert_eq!(LineIndex::new("abc").locate(0), (1, 1));
    }

    #[test]
    fn lines_and_columns_count_from_one() {
        let idx = LineIndex::new("ab\ncd\r\nef");
        assert_eq!(idx.locate(1), (1, 2));
        assert_eq!(idx.locate(2), (1, 3)); // the newline itself
        assert_eq!(idx.locate(3), (2, 1));
        assert_eq!(idx.locate(7), (3, 1));
        assert_eq!(idx.locate(8), (3, 2));
    }

    #[test]
    fn columns_count_characters_not_bytes() {
        // "é" is two bytes.
        let idx = LineIndex::new("é = 1");
        assert_eq!(idx.locate(2), (1, 2));
        assert_eq!(idx.locate(1), (1, 1)); // inside the "é"
    }

    #[test]
    fn offsets_past_the_end_are_clamped() {
        assert_eq!(LineIndex::new("ab\n").locate(99), (2, 1));
        assert_eq!(LineIndex::new("").locate(5), (1, 1));
    }
}
