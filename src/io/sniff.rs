//! What the first bytes of each input format look like. An input that is not a regular file
//! (a pipe, `/dev/stdin`, a device) is read without knowing its size; its first
//! [`SNIFF_BYTES`] are checked against the format its name claims before the rest is read, so
//! that `/dev/zero` or `/dev/urandom` named `mesh.msh` fails at once instead of being read up
//! to [`super::binary::MAX_STREAM_INPUT`] bytes. The checks are loose (they accept every file
//! the reader accepts); the reader then checks the whole file.

/// Most bytes of a non-regular input read before its start is checked.
pub const SNIFF_BYTES: usize = 64 << 10;

/// An input format, as far as its start tells.
#[derive(Debug, Clone, Copy)]
pub struct Format {
    /// The format with its article, for messages: "a Gmsh file".
    pub name: &'static str,
    /// What its start must be, for messages: "`$MeshFormat`".
    pub expected: &'static str,
    /// Whether a prefix of an input (at most [`SNIFF_BYTES`], the whole input when shorter)
    /// can start a file of this format.
    pub looks: fn(&[u8]) -> bool,
}

/// VTK XML (`.vtu`, `.pvtu`, `.pvd`, `.vti`, `.vtp`): markup, with a `<VTKFile` element.
pub const VTK_XML: Format = Format {
    name: "a VTK XML file",
    expected: "`<VTKFile`",
    looks: |b| trim_start(b).starts_with(b"<") && contains(b, b"<VTKFile"),
};

/// Legacy VTK (`.vtk`): the `# vtk DataFile Version x.y` line.
pub const VTK_LEGACY: Format = Format {
    name: "a legacy VTK file",
    expected: "`# vtk DataFile Version x.y`",
    looks: |b| {
        let t = trim_start(b);
        let n = t.len().min(22);
        t[..n].eq_ignore_ascii_case(&b"# vtk datafile version"[..n]) && n == 22
    },
};

/// Gmsh (`.msh`): the `$MeshFormat` section.
pub const GMSH: Format = Format {
    name: "a Gmsh file",
    expected: "`$MeshFormat`",
    looks: |b| trim_start(b).starts_with(b"$MeshFormat"),
};

/// Medit (`.mesh`, `.meshb`): the binary code 1 (either byte order), or the keyword
/// `MeshVersionFormatted` after blank and `#` comment lines.
pub const MEDIT: Format = Format {
    name: "a Medit file",
    expected: "`MeshVersionFormatted` or the binary code 1",
    looks: |b| {
        if b.len() >= 4 && (b[..4] == 1u32.to_le_bytes() || b[..4] == 1u32.to_be_bytes()) {
            return true;
        }
        let key = b"meshversionformatted";
        first_line(b).is_some_and(|l| {
            let l = trim_start(l);
            l.len() >= key.len() && l[..key.len()].eq_ignore_ascii_case(key)
        })
    },
};

/// NRRD (`.nrrd`, `.nhdr`): the `NRRD000x` magic.
pub const NRRD: Format = Format {
    name: "a NRRD file",
    expected: "`NRRD000`",
    looks: |b| b.starts_with(b"NRRD000"),
};

/// A JSON object (scene files).
pub const JSON_OBJECT: Format = Format {
    name: "a JSON scene",
    expected: "`{`",
    looks: |b| trim_start(b).starts_with(b"{"),
};

/// `b` without a UTF-8 byte order mark and leading ASCII whitespace.
fn trim_start(b: &[u8]) -> &[u8] {
    let b = b.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(b);
    let k = b.iter().take_while(|c| c.is_ascii_whitespace()).count();
    &b[k..]
}

fn contains(b: &[u8], needle: &[u8]) -> bool {
    b.windows(needle.len()).any(|w| w == needle)
}

/// The first line that is neither blank nor a `#` comment, without its comment; `None`
/// when no complete such line is in `b` (a last line without a newline counts only when
/// `b` is shorter than [`SNIFF_BYTES`], i.e. the whole input).
fn first_line(b: &[u8]) -> Option<&[u8]> {
    let whole = b.len() < SNIFF_BYTES;
    let mut rest = b;
    loop {
        let (line, next, complete) = match rest.iter().position(|&c| c == b'\n') {
            Some(i) => (&rest[..i], &rest[i + 1..], true),
            None => (rest, &rest[rest.len()..], whole),
        };
        let line = line.split(|&c| c == b'#').next().unwrap_or(&[]);
        if !trim_start(line).is_empty() {
            return complete.then_some(line);
        }
        if next.is_empty() {
            return None;
        }
        rest = next;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_know_their_starts() {
        assert!((VTK_XML.looks)(
            b"<?xml version=\"1.0\"?>\n<VTKFile type=\"x\">"
        ));
        assert!(!(VTK_XML.looks)(&[0u8; 100]));
        assert!((VTK_LEGACY.looks)(b"# vtk DataFile Version 3.0\n"));
        assert!(!(VTK_LEGACY.looks)(b"# vtk"));
        assert!((GMSH.looks)(b"\n$MeshFormat\n4.1 0 8\n"));
        assert!(!(GMSH.looks)(b"$Nodes"));
        assert!((MEDIT.looks)(b"# c\n\n meshversionformatted 2\n"));
        assert!((MEDIT.looks)(&[1, 0, 0, 0, 2, 0, 0, 0]));
        assert!(!(MEDIT.looks)(&[0u8; 64]));
        assert!((NRRD.looks)(b"NRRD0004\n"));
        assert!((JSON_OBJECT.looks)(b"\xEF\xBB\xBF {}"));
        assert!(!(JSON_OBJECT.looks)(b"[]"));
    }
}
