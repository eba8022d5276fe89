"""Run `stack train` in a torchrun process (tests/stack/train/test_distributed.py)."""

import argparse
import sys

import torch

from stack.commands.train import add_arguments, train_command

if __name__ == "__main__":
    torch.set_num_threads(1)
    p = argparse.ArgumentParser()
    add_arguments(p)
    sys.exit(train_command(p.parse_args(sys.argv[1:])))
