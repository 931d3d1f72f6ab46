//! IPv4 reassembly on adversarial input (issue 16): 64 k fragments of one
//! datagram that never completes, and 64 k datagrams that never complete
//! (the pending set always full, the oldest evicted). Both must stay linear:
//! well under 50 ms for the whole capture.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use oramg::io::pcap::parse_udp;
use oramg::sim::faults::fragment_flood;

fn reassembly(c: &mut Criterion) {
    let mut g = c.benchmark_group("reassembly");
    g.sample_size(20);
    for (name, one_set) in [
        ("one_set_64k_fragments", true),
        ("64k_sets_pending_full", false),
    ] {
        let flood = fragment_flood(65536, one_set);
        g.throughput(Throughput::Elements(65536));
        g.bench_function(name, |b| {
            b.iter(|| {
                let (datagrams, stats) = parse_udp(&flood).unwrap();
                assert!(datagrams.is_empty() && stats.fragments == 65536);
                stats
            })
        });
    }
    g.finish();
}

// The macros expand to undocumented public items.
mod group {
    #![allow(missing_docs)]
    use super::*;
    criterion_group!(benches, reassembly);
}
criterion_main!(group::benches);
