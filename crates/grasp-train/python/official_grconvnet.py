"""Writes random GR-ConvNet3 weights in the official layout, as the official code saves them.

usage: python3 official_grconvnet.py OUT_DIR CHANNEL_SIZE INPUT_CHANNELS SIZE

The classes below are those of the official grconvnet3.py / grasp_model.py (GenerativeResnet,
ResidualBlock, GraspModel), registered under the official module paths so that `torch.save(net)`
pickles them as train_network.py does. Writes, into OUT_DIR:
  model         the pickled model (`torch.save(net, ...)`, no extension, as the official repository)
  state.pth     its state dict
  io.pt         {"x": a random input, "pos"/"cos"/"sin"/"width": the eval-mode outputs}
Weights and batch-norm statistics are random (seeded); no third-party weights are involved.
"""
import os
import sys
import types
import warnings

warnings.filterwarnings("ignore")
import torch  # noqa: E402
import torch.nn as nn  # noqa: E402
import torch.nn.functional as F  # noqa: E402


class GraspModel(nn.Module):
    def __init__(self):
        super().__init__()


class ResidualBlock(nn.Module):
    def __init__(self, in_channels, out_channels, kernel_size=3):
        super().__init__()
        self.conv1 = nn.Conv2d(in_channels, out_channels, kernel_size, padding=1)
        self.bn1 = nn.BatchNorm2d(in_channels)
        self.conv2 = nn.Conv2d(in_channels, out_channels, kernel_size, padding=1)
        self.bn2 = nn.BatchNorm2d(in_channels)

    def forward(self, x_in):
        x = self.bn1(self.conv1(x_in))
        x = F.relu(x)
        x = self.bn2(self.conv2(x))
        return x + x_in


class GenerativeResnet(GraspModel):
    def __init__(self, input_channels=4, output_channels=1, channel_size=32, dropout=False, prob=0.0):
        super().__init__()
        c = channel_size
        self.conv1 = nn.Conv2d(input_channels, c, kernel_size=9, stride=1, padding=4)
        self.bn1 = nn.BatchNorm2d(c)
        self.conv2 = nn.Conv2d(c, c * 2, kernel_size=4, stride=2, padding=1)
        self.bn2 = nn.BatchNorm2d(c * 2)
        self.conv3 = nn.Conv2d(c * 2, c * 4, kernel_size=4, stride=2, padding=1)
        self.bn3 = nn.BatchNorm2d(c * 4)
        self.res1 = ResidualBlock(c * 4, c * 4)
        self.res2 = ResidualBlock(c * 4, c * 4)
        self.res3 = ResidualBlock(c * 4, c * 4)
        self.res4 = ResidualBlock(c * 4, c * 4)
        self.res5 = ResidualBlock(c * 4, c * 4)
        self.conv4 = nn.ConvTranspose2d(c * 4, c * 2, kernel_size=4, stride=2, padding=1, output_padding=1)
        self.bn4 = nn.BatchNorm2d(c * 2)
        self.conv5 = nn.ConvTranspose2d(c * 2, c, kernel_size=4, stride=2, padding=2, output_padding=1)
        self.bn5 = nn.BatchNorm2d(c)
        self.conv6 = nn.ConvTranspose2d(c, c, kernel_size=9, stride=1, padding=4)
        self.pos_output = nn.Conv2d(in_channels=c, out_channels=output_channels, kernel_size=2)
        self.cos_output = nn.Conv2d(in_channels=c, out_channels=output_channels, kernel_size=2)
        self.sin_output = nn.Conv2d(in_channels=c, out_channels=output_channels, kernel_size=2)
        self.width_output = nn.Conv2d(in_channels=c, out_channels=output_channels, kernel_size=2)
        self.dropout = dropout
        self.dropout_pos = nn.Dropout(p=prob)
        self.dropout_cos = nn.Dropout(p=prob)
        self.dropout_sin = nn.Dropout(p=prob)
        self.dropout_wid = nn.Dropout(p=prob)
        for m in self.modules():
            if isinstance(m, (nn.Conv2d, nn.ConvTranspose2d)):
                nn.init.xavier_uniform_(m.weight, gain=1)

    def forward(self, x_in):
        x = F.relu(self.bn1(self.conv1(x_in)))
        x = F.relu(self.bn2(self.conv2(x)))
        x = F.relu(self.bn3(self.conv3(x)))
        x = self.res1(x)
        x = self.res2(x)
        x = self.res3(x)
        x = self.res4(x)
        x = self.res5(x)
        x = F.relu(self.bn4(self.conv4(x)))
        x = F.relu(self.bn5(self.conv5(x)))
        x = self.conv6(x)
        return self.pos_output(x), self.cos_output(x), self.sin_output(x), self.width_output(x)


def register_official_modules():
    for name in ("inference", "inference.models"):
        sys.modules[name] = types.ModuleType(name)
    for name, classes in {
        "inference.models.grasp_model": (GraspModel, ResidualBlock),
        "inference.models.grconvnet3": (GenerativeResnet,),
    }.items():
        module = types.ModuleType(name)
        sys.modules[name] = module
        for cls in classes:
            cls.__module__ = name
            setattr(module, cls.__name__, cls)


def main(out, channel_size, input_channels, size):
    register_official_modules()
    torch.manual_seed(17)
    net = GenerativeResnet(input_channels=input_channels, channel_size=channel_size)
    with torch.no_grad():
        for m in net.modules():
            if isinstance(m, nn.BatchNorm2d):
                m.weight.uniform_(0.5, 1.5)
                m.bias.uniform_(-0.2, 0.2)
                m.running_mean.uniform_(-0.2, 0.2)
                m.running_var.uniform_(0.5, 2.0)
            elif isinstance(m, (nn.Conv2d, nn.ConvTranspose2d)):
                m.bias.uniform_(-0.1, 0.1)
    net.eval()
    os.makedirs(out, exist_ok=True)
    torch.save(net, os.path.join(out, "model"))
    torch.save(net.state_dict(), os.path.join(out, "state.pth"))
    x = torch.randn(1, input_channels, size, size)
    with torch.no_grad():
        pos, cos, sin, width = net(x)
    torch.save({"x": x, "pos": pos, "cos": cos, "sin": sin, "width": width}, os.path.join(out, "io.pt"))


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]))
