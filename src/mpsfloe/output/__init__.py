"""Run outputs: VTU/PVD snapshots for ParaView, JSON summary, CSV series."""
