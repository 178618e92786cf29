"""Base flows per second (atlas rows split over the ranks of mpirun) and the cost of the inverse map."""
import sys
import time

from granslepc import parallel
from granslepc.flows import atlas, inverse
from granslepc.physics.model import Material

comm = parallel.world()
size, rank = (comm.Get_size(), comm.Get_rank()) if comm is not None else (1, 0)
material = Material(e=0.6, phi=0.05)
grid = atlas.Grid.spaced((16.0, 23.0), 8, (0.01, 0.5), 12)
start = time.perf_counter()
result = atlas.compute(material, grid, roots=False, mapper=parallel.mapper(comm, progress=False))
elapsed = time.perf_counter() - start
if rank == 0:
    print(f"atlas {grid.shape[0]} x {grid.shape[1]} on {size} rank(s): {elapsed:.1f} s, "
          f"{grid.shape[0] * grid.shape[1] / elapsed:.2f} points/s, {int((result.status == 0).sum())} flows")
if "--atlas-only" not in sys.argv and rank == 0:
    for label in ("inverse map, cold (builds the guess atlas)", "inverse map, warm"):
        start = time.perf_counter()
        inverse.solve(material, 12.8, 0.13)
        print(f"{label}: {time.perf_counter() - start:.1f} s")
