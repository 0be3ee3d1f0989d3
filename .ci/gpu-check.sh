#!/usr/bin/env bash
# The CUDA checks (CI has no GPU) as one prepared run, for a machine with an NVIDIA GPU whose
# python3 has PyTorch 2.11 (the `grasp` binary is built elsewhere against the same libtorch, e.g. by
# any `cargo xtask` command, as target/release/grasp, and stripped to travel):
#   1. `grasp doctor` and the libraries the binary resolves there;
#   2. `grasp bench-infer --device cuda` of both nets at 224 px (bf16 and fp32);
#   3. the label study at 224 px (issue 18, item 4): `grasp reproduce --device cuda` of the paper
#      net with ggt, binary and 2-D Gaussian labels, seeds 0-2, one process each, all at once,
#      until DEADLINE_S seconds from the start; runs still training then are stopped.
# Everything comes back as at most 8 files in $OUT: env.txt, doctor.json, bench-infer.jsonl,
# and runs.tar.gz (each run folder without its checkpoints: config, curve, result.json, log).
# Back home, `tar -xzf runs.tar.gz -C WORK` and `grasp reproduce --label-sizes 112,224 --work WORK`
# merge the finished CUDA runs beside the CPU ones, marked as made on CUDA.
#
# usage: OUT=/tmp/out GRASP_BIN=target/gpu/grasp DEADLINE_S=500 .ci/gpu-check.sh
# (TORCH_DIR: another torch folder than python3's; WORK: the runs' folder; SKIP_BENCH=1: no step 2)
set -u
bin=${GRASP_BIN:-target/release/grasp}
out=${OUT:?set OUT to the folder whose files come back}
deadline_s=${DEADLINE_S:-500}
device=${DEVICE:-cuda} # DEVICE=cpu tries the script's flow on a machine without a GPU
work=${WORK:-/tmp/grasp-gpu-work}
start_s=$(date +%s)
left_s() { echo $((deadline_s - ($(date +%s) - start_s))); }
mkdir -p "$out" "$work"

# libtorch from the machine's PyTorch, with the CUDA libraries of its nvidia-* wheels.
torch_dir=${TORCH_DIR:-$(python3 -c 'import os, torch; print(os.path.dirname(torch.__file__))')}
libs=$torch_dir/lib
for d in "$torch_dir"/../nvidia/*/lib "$torch_dir"/../nvidia/*/*/lib; do [ -d "$d" ] && libs=$libs:$d; done
export LD_LIBRARY_PATH=$libs:${LD_LIBRARY_PATH:-}
{
  date -u; nvidia-smi; grep -m1 'model name' /proc/cpuinfo; nproc
  python3 -c 'import torch; print("torch", torch.__version__, "cuda", torch.version.cuda, torch.cuda.is_available())'
  echo "--- libraries the binary resolves"; ldd "$bin" | grep -E 'not found|torch|c10|cudart|cudnn'
} > "$out/env.txt" 2>&1
if ! "$bin" doctor --json > "$out/doctor.json" 2>&1; then
  echo "grasp doctor failed: see doctor.json and env.txt"; cat "$out/doctor.json"; exit 1
fi

for model in paper grconvnet; do
  [ -n "${SKIP_BENCH:-}" ] && break
  for precision in bf16 fp32; do
    timeout 60 "$bin" bench-infer --model "$model" --device "$device" --precision "$precision" --size 224 \
      --iters 100 --warmup 20 --json >> "$out/bench-infer.jsonl" 2>&1
  done
done

# The label study. The 112 px runs are the bank's (any device), so only the 224 px ones train.
# The first process generates the synthetic scenes; the others start once they exist.
study() { # VARIANT SEED
  cp docs/results/runs.json "$work/bank-$1-$2.json"
  [ "$(left_s)" -gt 10 ] || { echo "no time left to start" > "$work/log-$1-$2.txt"; return; }
  timeout "$(left_s)" "$bin" reproduce --budget quick --device "$device" --datasets synthetic \
    --label-sizes 224 --variants "$1" --seeds 3 --only-seeds "$2" --threads 2 --work "$work" \
    --bank "$work/bank-$1-$2.json" --out "$work/report-$1-$2" > "$work/log-$1-$2.txt" 2>&1
  echo "rc=$? at $(( $(date +%s) - start_s )) s" >> "$work/log-$1-$2.txt"
}
study paper 0 &
first=$!
while [ -z "$(ls "$work"/data/*/synth.json 2>/dev/null)" ] && [ "$(left_s)" -gt 0 ] && kill -0 $first 2>/dev/null; do
  sleep 2
done
echo "scenes ready at $(( $(date +%s) - start_s )) s" >> "$out/env.txt"
for v in paper binary-labels gauss2d-labels; do
  for s in 0 1 2; do
    if [ "$v/$s" != paper/0 ]; then study "$v" "$s" & fi
  done
done
wait
nvidia-smi --query-gpu=memory.used,utilization.gpu --format=csv >> "$out/env.txt" 2>&1
echo "done at $(( $(date +%s) - start_s )) s" >> "$out/env.txt"
(cd "$work" && tar -czf "$out/runs.tar.gz" --exclude=checkpoints --exclude=data --exclude='bank-*' --exclude='report-*' .)
ls -la "$out"
