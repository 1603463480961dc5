"""Where perception runs: the device (``--device cpu|cuda|auto``), the arithmetic precision,
and the process group of a ``torchrun`` launch.

One code path for a laptop CPU, a GPU and many processes: `resolve_device`
turns the flag into a `torch.device` (or a one-line error when CUDA is asked
for and absent), `autocast` gives bfloat16 mixed precision on either device
(worth it only on a CPU with AMX: there bf16 matmuls ran 3-11x faster than
fp32, elsewhere slower; `lscpu` tells), and `ProcessGroup.from_env` joins the
group torchrun starts (gloo on CPU, NCCL on CUDA) or stands alone when there is
none.
"""

from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass

import torch

from scenes.errors import UserError


class DeviceError(UserError, RuntimeError):
    """A device or process layout that cannot be used here."""


def resolve_device(name: str) -> torch.device:
    """``"auto"`` (a GPU if torch sees one, else the CPU), ``"cpu"`` or ``"cuda"``."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cpu":
        return torch.device("cpu")
    if name == "cuda":
        if not torch.cuda.is_available():
            cuda = torch.version.cuda
            build = "a CPU-only build" if cuda is None else f"CUDA {cuda}"
            raise DeviceError(f"--device cuda: torch ({torch.__version__}, {build}) sees no CUDA"
                              " GPU; use --device cpu (or auto)")
        return torch.device("cuda", int(os.environ.get("LOCAL_RANK", 0)))
    raise DeviceError(f"unknown device {name!r}: use auto, cpu or cuda")


def autocast(device: torch.device, precision: str):
    """The context to run a forward pass in: bfloat16 mixed precision, or plain float32.

    Under bf16, matmuls and convolutions run in bfloat16; the selective scan's state,
    the pose heads' outputs and the losses stay float32 (see their modules).
    """
    if precision == "fp32":
        return contextlib.nullcontext()
    if precision != "bf16":
        raise DeviceError(f"unknown precision {precision!r}: use fp32 or bf16")
    return torch.autocast(device.type, dtype=torch.bfloat16)


@dataclass(frozen=True)
class ProcessGroup:
    """This process's place in a torchrun launch (rank 0 of 1 when there is none)."""

    rank: int = 0
    world_size: int = 1
    device: str = "cpu"
    """Where collective tensors live (NCCL needs them on the GPU)."""

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @classmethod
    def from_env(cls, device: torch.device) -> ProcessGroup:
        """Joins the process group torchrun describes in the environment (RANK, WORLD_SIZE,
        MASTER_ADDR, ...), with gloo on the CPU and NCCL on CUDA."""
        world = int(os.environ.get("WORLD_SIZE", "1"))
        if world == 1:
            return cls()
        import torch.distributed as dist

        if not dist.is_initialized():
            dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
        return cls(dist.get_rank(), dist.get_world_size(), str(device))

    def all_agree(self, flag: bool) -> bool:
        """True when ``flag`` is true on rank 0 (every rank gets rank 0's decision)."""
        if self.world_size == 1:
            return flag
        import torch.distributed as dist

        value = torch.tensor([int(flag)], device=self.device)
        dist.broadcast(value, src=0)
        return bool(value.item())

    def gather_strings(self, text: str) -> list[str]:
        """``text`` of every rank, in rank order."""
        if self.world_size == 1:
            return [text]
        import torch.distributed as dist

        out: list[str | None] = [None] * self.world_size
        dist.all_gather_object(out, text)
        return [str(s) for s in out]

    def close(self, together: bool = True) -> None:
        """Ends the group; ``together``: first waits until every rank is here.

        Without the wait a rank that is done early tears its connections down while rank 0
        still writes the checkpoint, and gloo can abort the other side (a SIGABRT seen once
        in the 2-process test on a busy machine). An interrupted run's ranks may stop apart,
        so it does not wait.
        """
        if self.world_size > 1:
            import torch.distributed as dist

            if together:
                dist.barrier()
            dist.destroy_process_group()
