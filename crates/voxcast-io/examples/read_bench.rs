//! Times `voxcast_io::read` on one file or folder: `read_bench PATH [N]` prints one line per
//! read, `ms=<milliseconds>`, after one untimed warm-up read (page cache). A read includes
//! decoding, rescaling and the value-range pass over every voxel (so memory-mapped data are
//! really read).
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(path) = args.next() else {
        eprintln!("usage: read_bench PATH [N]");
        std::process::exit(2);
    };
    let n: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(5);
    let opts = voxcast_io::ReadOptions::default();
    let path = std::path::Path::new(&path);
    let f = voxcast_io::read(path, &opts).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });
    eprintln!(
        "{} {:?} {} range {:?}",
        f.format_name(),
        f.volume.grid().dims,
        f.volume.data().voxel_type(),
        f.volume.range()
    );
    drop(f);
    for _ in 0..n {
        let t = Instant::now();
        let f = voxcast_io::read(path, &opts).expect("read");
        let ms = t.elapsed().as_secs_f64() * 1e3;
        std::hint::black_box(&f);
        println!("ms={ms:.2}");
    }
}
