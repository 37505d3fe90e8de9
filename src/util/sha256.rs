//! SHA-256 as lower-case hex, by the `sha2` crate: the hashes of a model's
//! inputs (its provenance) and of a sweep's definition.

use std::io::Read;
use std::path::Path;

use sha2::{Digest, Sha256};

/// Size of the blocks [`file_sha256`] reads.
const FILE_BLOCK: usize = 64 * 1024;

/// The SHA-256 of `data` as 64 lower-case hex digits.
///
/// ```
/// assert_eq!(
///     frictionlab::util::sha256::hex_digest(b"abc"),
///     "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
/// );
/// ```
pub fn hex_digest(data: &[u8]) -> String {
    hex(&Sha256::digest(data))
}

fn hex(digest: &[u8]) -> String {
    use std::fmt::Write as _;
    digest.iter().fold(String::with_capacity(64), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    })
}

/// The SHA-256 of a file's bytes, streamed in blocks, as lower-case hex.
///
/// # Errors
/// The I/O error opening or reading the file.
pub fn file_sha256(path: &Path) -> std::io::Result<String> {
    let mut file = std::fs::File::open(path)?;
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; FILE_BLOCK];
    loop {
        let n = file.read(&mut buf)?;
        if n == 0 {
            break;
        }
        hasher.update(&buf[..n]);
    }
    Ok(hex(&hasher.finalize()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fips_180_4_example_vectors() {
        // FIPS 180-4 / NIST CSRC examples: "abc", the 448-bit two-block
        // message, and the empty message.
        assert_eq!(
            hex_digest(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_eq!(
            hex_digest(b"abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1"
        );
        assert_eq!(
            hex_digest(b""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
    }

    #[test]
    fn file_digest_matches_sha256sum() {
        // 150 000 bytes (more than two 64 KiB read blocks) of
        // `(i * 131 + 7) mod 251`; the expected value is from GNU coreutils
        // `sha256sum` on the same file, computed once when this test was
        // written.
        let data: Vec<u8> = (0..150_000u64)
            .map(|i| ((i * 131 + 7) % 251) as u8)
            .collect();
        let dir = std::env::temp_dir().join(format!("frictionlab-sha256-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("block.bin");
        std::fs::write(&path, &data).unwrap();
        let got = file_sha256(&path).unwrap();
        std::fs::remove_file(&path).ok();
        std::fs::remove_dir(&dir).ok();
        assert_eq!(got, hex_digest(&data));
        assert_eq!(
            got,
            "af6825bbea33a4ae250cd5f3ffdc0ca52327e03ce4b708ca25961edbb7e31f4f"
        );
    }

    #[test]
    fn missing_file_is_an_io_error() {
        let e = file_sha256(Path::new("/nonexistent/frictionlab/file")).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::NotFound);
    }
}
