"""torchrun, working on Debian 12: `python3 -m embert.launch TORCHRUN_ARGS` is `torchrun
TORCHRUN_ARGS` (torch.distributed.run, the same flags).

PyTorch before 2.0 reads torchrun's --redirects and --tee ("0" by default) by iterating over
its Std flags, and on Python 3.11 that iteration skips NONE (0) and ALL (3): Debian's torchrun
(PyTorch 1.13, Python 3.11) then fails in every run with "'NoneType' object has no attribute
'get'". This reads those values as PyTorch 2 does; where torchrun reads them itself, it changes
nothing.
"""
import re

from torch.distributed import run
from torch.distributed.elastic.multiprocessing import api


def std_from_str(vm):
    """Std.from_str of PyTorch 2: "1" -> Std.OUT, "0:3,1:0" -> {0: Std.ALL, 1: Std.NONE}."""
    if re.match(api._VALUE_REGEX, vm):
        return api.Std(int(vm))
    if re.match(api._MAPPING_REGEX, vm):
        return {int(i): api.Std(int(v)) for i, v in (item.split(":") for item in vm.split(","))}
    raise ValueError(f"{vm} does not match: <{api._VALUE_REGEX}> or <{api._MAPPING_REGEX}>")


def main():
    if api.Std.from_str("0") is None:
        api.Std.from_str = staticmethod(std_from_str)
    run.main()


if __name__ == "__main__":
    main()
