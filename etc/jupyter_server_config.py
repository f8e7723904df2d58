# Jupyter server configuration of `make lab` (passed with --config): notebooks are saved
# without outputs, so running a notebook in the lab (and its autosave) leaves git status clean.
from magnav.repro.notebook_check import pre_save_hook

c = get_config()  # noqa: F821 (provided by Jupyter when it loads this file)
c.FileContentsManager.pre_save_hook = pre_save_hook
