"""mpsfloe: the MPS method (Moving Particle Semi-implicit) with floating rigid bodies.

The command is `mpsfloe` (cli.py); from Python (a notebook):

    import mpsfloe
    case = mpsfloe.load_case("floe_at_plate", particles__spacing_m=0.02)
    run_dir = mpsfloe.run("floe_at_plate", out="runs/fap", end_time_s=1.0, particles__spacing_m=0.02)
    bodies = mpsfloe.read_bodies(run_dir)        # a pandas DataFrame

(api.py). `import mpsfloe` loads nothing heavy and changes no process-wide setting; the
command and `mpsfloe.run` make the few a run wants (process.py).
"""
__version__ = "0.2.0"

_API = ("load_case", "run", "read_bodies", "read_gauges", "read_loads", "read_contacts", "read_modes", "read_summary")
__all__ = ["__version__", *_API]


def __getattr__(name):
    if name in _API:
        from mpsfloe import api
        return getattr(api, name)
    raise AttributeError(f"module 'mpsfloe' has no attribute '{name}'")
