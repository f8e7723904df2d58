# Jupyter server configuration of `make lab` (passed with --config): notebooks are saved
# without outputs, so running a notebook in the lab (and its autosave) leaves git status clean;
# the kernels' sockets are encrypted as in `make figures` (magnav.repro.notebooks.kernel_config),
# so a kernel does not warn "running over TCP without encryption" at every start.
from magnav.repro.notebook_check import pre_save_hook
from magnav.repro.notebooks import kernel_config

c = get_config()  # noqa: F821 (provided by Jupyter when it loads this file)
c.FileContentsManager.pre_save_hook = pre_save_hook
c.KernelManager.transport_encryption = kernel_config().KernelManager.transport_encryption
