"""The PyTorch side of `grasp bench-infer --against-pytorch` and `grasp bench-train --against-pytorch`.

usage: python3 pytorch_bench.py infer|train SIZE BATCH THREADS CHANNEL_SIZE INPUT_CHANNELS

Builds the official GR-ConvNet3 (official_grconvnet.py, next to this file) in two layouts, eager
NCHW and channels-last, then serves timed passes on a line protocol so that the Rust side can
interleave them with its own passes (ABAB: host noise hits both sides alike):
  stdout, first line: {"ready": true, "torch": ..., "threads": ..., "parameters": ...}
  stdin "nchw" or "channels_last": one pass in that layout; stdout: its wall time in ms
  stdin "quit" (or end of input): exit
A pass is what a GR-ConvNet user runs: `infer` a batch-BATCH forward in eval mode without grad;
`train` one step of the official recipe (forward in train mode, smooth L1 on the four maps
against fixed targets, backward, Adam). Both layouts start from the same seeded weights.
"""
import json
import os
import sys
import time
import warnings

warnings.filterwarnings("ignore")
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import torch  # noqa: E402
import torch.nn.functional as F  # noqa: E402
from official_grconvnet import GenerativeResnet  # noqa: E402

LAYOUTS = {"nchw": torch.contiguous_format, "channels_last": torch.channels_last}


class Side:
    def __init__(self, mode, size, batch, channel_size, inputs, layout):
        torch.manual_seed(0)
        self.mode = mode
        self.net = GenerativeResnet(input_channels=inputs, channel_size=channel_size)
        fmt = LAYOUTS[layout]
        self.net = self.net.to(memory_format=fmt)
        self.x = torch.rand(batch, inputs, size, size).contiguous(memory_format=fmt)
        if mode == "infer":
            self.net.eval()
        else:
            self.net.train()
            self.targets = [torch.rand(batch, 1, size, size) for _ in range(4)]
            self.opt = torch.optim.Adam(self.net.parameters(), lr=1e-4)

    def step(self):
        if self.mode == "infer":
            with torch.no_grad():
                out = self.net(self.x)
            # The outputs as a user reads them (fp32, NCHW).
            return [o.contiguous() for o in out]
        out = self.net(self.x)
        loss = sum(F.smooth_l1_loss(o, t) for o, t in zip(out, self.targets))
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        return loss


def main(mode, size, batch, threads, channel_size, inputs):
    if mode not in ("infer", "train"):
        raise SystemExit(f"mode must be infer or train, got {mode!r}")
    torch.set_num_threads(threads)
    sides = {name: Side(mode, size, batch, channel_size, inputs, name) for name in LAYOUTS}
    parameters = sum(p.numel() for p in sides["nchw"].net.parameters())
    info = {"ready": True, "torch": torch.__version__, "threads": torch.get_num_threads(), "parameters": parameters}
    print(json.dumps(info), flush=True)
    for line in sys.stdin:
        cmd = line.strip()
        if cmd == "quit":
            break
        if cmd not in sides:
            print(f"error: unknown layout {cmd!r}", flush=True)
            continue
        t0 = time.perf_counter()
        sides[cmd].step()
        print(f"{(time.perf_counter() - t0) * 1e3:.4f}", flush=True)


if __name__ == "__main__":
    if len(sys.argv) != 7:
        raise SystemExit(__doc__)
    main(sys.argv[1], *(int(a) for a in sys.argv[2:]))
