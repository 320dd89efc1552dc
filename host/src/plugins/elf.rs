//! A look at a library file before it is handed to the dynamic loader: a truncated or corrupt
//! ELF file can make `dlopen` map pages past the end of the file, and the first touch of such a
//! page kills the process (SIGBUS). A file whose headers, program segments or section table
//! reach past its end is refused here with the reason.

use std::io::Read;
use std::path::Path;

/// `ET_DYN`: a shared object.
const SHARED_OBJECT: u16 = 3;
/// `PT_LOAD`: a segment the loader maps from the file.
const LOADABLE: u32 = 1;
/// Program headers read at most (a plugin has about ten).
const MAX_PROGRAM_HEADERS: u64 = 4096;

/// Why `path` is not a loadable 64-bit little-endian ELF shared object, or `None` when its
/// headers, loadable segments and section table all lie inside the file.
pub fn elf_problem(path: &Path) -> Option<String> {
    let len = match std::fs::metadata(path) {
        Ok(m) => m.len(),
        Err(e) => return Some(format!("cannot read it ({e})")),
    };
    let mut file = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) => return Some(format!("cannot read it ({e})")),
    };
    let mut header = [0u8; 64];
    if len < 64 || file.read_exact(&mut header).is_err() {
        return Some(format!(
            "{len} bytes: too short for an ELF header (64 bytes)"
        ));
    }
    if &header[..4] != b"\x7fELF" {
        return Some("not an ELF file (no \\x7fELF magic at byte 0)".to_owned());
    }
    if header[4] != 2 || header[5] != 1 {
        return Some(format!(
            "byte 4-5: ELF class {} / data {}; expected a 64-bit little-endian library",
            header[4], header[5]
        ));
    }
    let u16_at = |o: usize| u64::from(u16::from_le_bytes([header[o], header[o + 1]]));
    let u64_at = |o: usize| u64::from_le_bytes(header[o..o + 8].try_into().unwrap_or([0; 8]));
    if u16_at(16) != u64::from(SHARED_OBJECT) {
        return Some(format!(
            "byte 16: ELF type {}; expected a shared object (3)",
            u16_at(16)
        ));
    }
    let (phoff, phentsize, phnum) = (u64_at(0x20), u16_at(0x36), u16_at(0x38));
    let (shoff, shentsize, shnum) = (u64_at(0x28), u16_at(0x3A), u16_at(0x3C));
    let end = |off: u64, size: u64, n: u64| off.checked_add(size.checked_mul(n)?);
    let truncated = |what: &str, reach: Option<u64>| {
        Some(format!(
            "truncated or corrupt: its {what} reach{} but the file has {len} bytes",
            reach.map_or(" past any size".to_owned(), |r| format!(" byte {r}"))
        ))
    };
    match end(phoff, phentsize, phnum) {
        Some(r) if r <= len => {}
        r => return truncated("program headers", r),
    }
    match end(shoff, shentsize, shnum) {
        Some(r) if r <= len => {}
        r => return truncated("section headers", r),
    }
    if phentsize < 56 || phnum > MAX_PROGRAM_HEADERS {
        return Some(format!(
            "program header table of {phnum} entries of {phentsize} bytes; expected entries of 56 bytes"
        ));
    }
    let mut table = vec![0u8; (phentsize * phnum) as usize];
    let read = std::io::Seek::seek(&mut file, std::io::SeekFrom::Start(phoff))
        .and_then(|_| file.read_exact(&mut table));
    if let Err(e) = read {
        return Some(format!("cannot read its program headers ({e})"));
    }
    for entry in table.chunks_exact(phentsize as usize) {
        let kind = u32::from_le_bytes(entry[0..4].try_into().unwrap_or([0; 4]));
        let field = |o: usize| u64::from_le_bytes(entry[o..o + 8].try_into().unwrap_or([0; 8]));
        if kind == LOADABLE {
            match field(8).checked_add(field(32)) {
                Some(r) if r <= len => {}
                r => return truncated("loadable segments", r),
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_running_test_binary_passes_and_its_truncated_copies_do_not() {
        // The test executable is a position-independent ELF: patch its type to a shared
        // object to stand in for a plugin library.
        let exe = std::env::current_exe().unwrap();
        let mut bytes = std::fs::read(&exe).unwrap();
        bytes[16] = SHARED_OBJECT as u8;
        bytes[17] = 0;
        let dir = tempfile::tempdir().unwrap();
        let whole = dir.path().join("librobcal_whole.so");
        std::fs::write(&whole, &bytes).unwrap();
        assert_eq!(elf_problem(&whole), None);
        for cut in [4096, bytes.len() / 2, bytes.len() - 1] {
            let part = dir.path().join(format!("librobcal_cut{cut}.so"));
            std::fs::write(&part, &bytes[..cut]).unwrap();
            let problem = elf_problem(&part).expect("a truncated copy is refused");
            assert!(problem.contains("truncated"), "{problem}");
        }
        let text = dir.path().join("librobcal_text.so");
        std::fs::write(&text, "not a library at all; ".repeat(8)).unwrap();
        assert!(elf_problem(&text).unwrap().contains("not an ELF file"));
    }
}
