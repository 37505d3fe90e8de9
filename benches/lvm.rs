//! LVM speed: one hour of two channels at 1 kHz (3.6 million rows, tab
//! separated, six-decimal values as LabVIEW writes them), the case:
//! `read_lvm` must be at least 5 times faster than Python's `lvm_read` on
//! the same file. Also times `write_lvm` of the recording read.
//!
//! The file is generated once, into
//! `$TMPDIR/frictionlab-bench/lvm_1h_2ch_1khz.lvm` (about 60 MB), by integer
//! arithmetic only, so `benches/lvm_read_baseline.py` writes the very same
//! bytes when it has to generate the file itself; by default it reads the
//! file this bench wrote.
//!
//! Run: `cargo bench --bench lvm`, then
//! `python3 benches/lvm_read_baseline.py`.

use std::fs;
use std::hint::black_box;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};

use frictionlab::acquire::lvm::{read_lvm, write_lvm};

/// One hour at 1 kHz.
const ROWS: u64 = 3_600_000;

/// Where the bench file lives; the Python baseline uses the same path.
fn bench_file() -> PathBuf {
    std::env::temp_dir()
        .join("frictionlab-bench")
        .join("lvm_1h_2ch_1khz.lvm")
}

/// `micro` millionths as LabVIEW's `%.6f` writes them.
fn write_micro(w: &mut impl Write, micro: i64) -> io::Result<()> {
    let sign = if micro < 0 { "-" } else { "" };
    let m = micro.unsigned_abs();
    write!(w, "{sign}{}.{:06}", m / 1_000_000, m % 1_000_000)
}

/// Writes the bench file: LabVIEW's header, then a friction force of about
/// 0.0525 N riding a slow triangle, and a belt speed sawtooth of ±0.25 m/s,
/// both with xorshift noise of ±0.001. The same generator is in
/// `lvm_read_baseline.py`.
fn generate(path: &Path) -> io::Result<()> {
    fs::create_dir_all(path.parent().expect("the bench file is in a folder"))?;
    let partial = path.with_extension("lvm.partial");
    let mut w = BufWriter::with_capacity(1 << 20, fs::File::create(&partial)?);
    w.write_all(
        b"LabVIEW Measurement\t\nWriter_Version\t2\nReader_Version\t2\nSeparator\tTab\n\
          Decimal_Separator\t.\nMulti_Headings\tNo\nX_Columns\tNo\nTime_Pref\tAbsolute\n\
          Operator\tfrictionlab\nDate\t2024/05/17\nTime\t10:00:00.000000\n\
          ***End_of_Header***\t\n\t\n",
    )?;
    w.write_all(
        b"Channels\t2\t\t\nSamples\t3600000\t3600000\t\nDate\t2024/05/17\t2024/05/17\t\n\
          Time\t10:00:00.000000\t10:00:00.000000\t\nY_Unit_Label\tN\tm/s\t\n\
          X_Dimension\tTime\tTime\t\nX0\t0.0000000000000000E+0\t0.0000000000000000E+0\t\n\
          Delta_X\t0.001000\t0.001000\t\n***End_of_Header***\t\t\t\n\
          X_Value\tfriction force\tbelt speed\tComment\n",
    )?;
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    for i in 0..ROWS {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let noise_force = ((state >> 40) % 2001) as i64 - 1000;
        let noise_speed = ((state >> 20) % 2001) as i64 - 1000;
        let phase = (i % 4000) as i64;
        let triangle = if phase < 2000 { phase } else { 4000 - phase };
        let force = 52_530 + triangle + noise_force;
        let speed = (i % 10_000) as i64 * 50 - 250_000 + noise_speed;
        w.write_all(b"\t")?;
        write_micro(&mut w, force)?;
        w.write_all(b"\t")?;
        write_micro(&mut w, speed)?;
        w.write_all(b"\n")?;
    }
    w.flush()?;
    drop(w);
    fs::rename(&partial, path)
}

fn bench(c: &mut Criterion) {
    let path = bench_file();
    if !path.exists() {
        generate(&path).expect("writes the bench file");
    }
    let size = fs::metadata(&path).expect("bench file").len();
    let rec = read_lvm(&path, None).expect("reads the bench file");
    assert_eq!(rec.channels.len(), 2);
    assert!(rec.channels.iter().all(|ch| ch.len() == ROWS as usize));
    eprintln!("bench file {} ({size} bytes)", path.display());

    let mut group = c.benchmark_group("lvm");
    group.sample_size(10);
    group.warm_up_time(Duration::from_secs(2));
    group.measurement_time(Duration::from_secs(10));
    group.bench_function("read_lvm_1h_2ch_1khz", |b| {
        b.iter(|| black_box(read_lvm(black_box(&path), None).expect("reads")))
    });
    group.bench_function("write_lvm_1h_2ch_1khz", |b| {
        b.iter(|| write_lvm(io::sink(), black_box(&rec)).expect("writes"))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
