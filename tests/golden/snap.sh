#!/usr/bin/env bash
# Usage: tests/golden/snap.sh BIN OUTDIR
# Runs a fixed set of jobs with the frictionlab binary BIN (the shipped
# recordings, twins of both belt kinds, the colas2019 recordings, a driven
# twin; back-solve, auto, output error, compare) and keeps everything they
# write and print in OUTDIR (see tests/golden/README.md).
set -u
BIN=$(realpath "$1"); OUT=$(realpath -m "$2"); R=$(cd "$(dirname "$0")/../.." && pwd)
rm -rf "$OUT"; mkdir -p "$OUT"; cd "$OUT"
j() { local name=$1; shift; echo "== $name" >> log.txt; ( "$@" ) > "$name.stdout" 2> "$name.stderr"; echo "rc=$?" >> log.txt; }
cp -r $R/recordings rec
j run $BIN run --manifest rec/run.toml --out-dir rep_run --models-dir models_run
j id_auto $BIN identify rec/belt_positive.lvm rec/belt_negative.lvm --rig rec/rig.toml --tare 1 --belt-speed-m-per-s 0.0333 --belt-speed-m-per-s -0.0333 --positive auto --negative auto --out m_auto.json
j id_oe $BIN identify rec/belt_positive.lvm --rig rec/rig.toml --tare 1 --belt-speed-m-per-s 0.0333 --method output-error --out m_oe.json
# twins
j em_two $BIN emulate --rig rec/rig.toml --duration 20 --sample-rate-hz 2000 --seed 3 --rest 1 --out two.lvm
j id_two $BIN identify two.lvm --rig rec/rig.toml --tare 1 --positive stribeck --negative negative-slope --out m_two.json
j cmp_two $BIN compare --recording two.lvm --model m_two.json --rig rec/rig.toml --tare 1 --out-dir rep_two
j id_two_cv $BIN identify two.lvm --rig rec/rig.toml --tare 1 --positive coulomb-viscous --negative linear --out m_two_cv.json
# colas
C=$R/fixtures/colas2019
j id_c42 $BIN identify $C/k168Nm_v42_first60s.csv --rig $C/rig.toml --out m_c42.json
j cmp_c42 $BIN compare --recording $C/k168Nm_v42_first60s.csv --rig $C/rig.toml --model m_c42.json --out-dir rep_c42
j id_c42oe $BIN identify $C/k168Nm_v42_first60s.csv --rig $C/rig.toml --method output-error --negative auto --out m_c42oe.json
j id_c1100 $BIN identify $C/k168Nm_v1100.csv --rig $C/rig.toml --belt-speed-m-per-s=-1100e-6 --negative stribeck --out m_c1100.json
# driven twin
j em_dr $BIN emulate --rig rec/driven/rig.toml --duration 30 --sample-rate-hz 1000 --seed 2 --out dr.csv
j id_dr $BIN identify dr.csv --rig rec/driven/rig.toml --out m_dr.json
j id_dr2 $BIN identify dr.csv --rig rec/driven/rig.toml --positive stribeck --negative stribeck --out m_dr2.json
j cmp_dr $BIN compare --recording dr.csv --rig rec/driven/rig.toml --model m_dr.json --out-dir rep_dr
j id_dr3 $BIN identify dr.csv --rig rec/driven/rig.toml --positive linear --negative linear --out m_dr3.json
j id_dr4 $BIN identify dr.csv --rig rec/driven/rig.toml --symmetric --positive negative-slope --out m_dr4.json
