"""Built-in sweep files: the thesis's parameter studies (``swarmmap sweep list``)."""
