# ESyS-Particle 2.3.5 (RotSphere, RotBondPrms) on a packing written by
# `cargo run --release -p dem-exp --example peer_export -- N DIR`: the same spheres and
# bonds (connections made by hand), the sample's mean beam stiffnesses, strengths out of
# reach, no other interaction, one face pulled.
# Run from DIR:  mpirun --allow-run-as-root -np 2 esysparticle PATH/TO/docs/peers/esys_rotbond.py
# (one master and one worker: one core computes). Prints bond-updates per second.
import os
import sys
import time

from esys.lsm import *
from esys.lsm.util import *

# peer_sample.py sits beside this script.
sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
import peer_sample

params, spheres, bonds = peer_sample.read()
xs, ys, zs = ([s[c] for s in spheres] for c in range(3))
pad = 4.0 * params['rmax']

sim = LsmMpi(numWorkerProcesses=1, mpiDimList=[1, 1, 1])
sim.initNeighbourSearch(particleType="RotSphere", gridSpacing=4.0 * params['rmax'],
                        verletDist=0.2 * params['rmax'])
sim.setTimeStepSize(params['dt'])
lo = (min(xs) - pad, min(ys) - pad, min(zs) - pad)
hi = (max(xs) + pad, max(ys) + pad, max(zs) + pad)
sim.setSpatialDomain(BoundingBox(Vec3(*lo), Vec3(*hi)))
# The spheres (tag 2 on the pulled face) and the bonds (tag 1) as an LSMGeometry file, read
# in C++: made one by one from Python, a 100k sample took longer than 400 s to set up.
zhi = params['zhi'] - 2.0 * params['rmax']
with open('sample.geo', 'w') as geo:
    geo.write('LSMGeometry 1.2\nBoundingBox %r %r %r %r %r %r\n' % (lo + hi))
    geo.write('PeriodicBoundaries 0 0 0\nDimension 3D\nBeginParticles\nSimple\n%d\n' % len(spheres))
    for i, (x, y, z, r) in enumerate(spheres):
        geo.write('%r %r %r %r %d %d\n' % (x, y, z, r, i, 2 if z > zhi else 0))
    geo.write('EndParticles\nBeginConnect\n%d\n' % len(bonds))
    for i, j in bonds:
        geo.write('%d %d 1\n' % (i, j))
    geo.write('EndConnect\n')
sim.readGeometry('sample.geo')
for tag in (0, 2):
    sim.setParticleDensity(tag, -1, 2500.0)
huge = 1e30
sim.createInteractionGroup(RotBondPrms(
    name="bonds", normalK=params['kr'], shearK=params['ks'], torsionK=params['kt'],
    bendingK=2.0 * params['kb'], normalBrkForce=huge, shearBrkForce=huge,
    torsionBrkForce=huge, bendingBrkForce=huge, tag=1, scaling=False))
v = 1e-4 * (params['zhi'] - params['zlo']) / (1000 * params['dt'])
sim.setTaggedParticleVelocity(2, Vec3(0.0, 0.0, v))
n = len(bonds)
steps = max(20, int(4e6 / n))
sim.setNumTimeSteps(20 + steps)
for _ in range(20):
    sim.runTimeStep()
t = time.time()
for _ in range(steps):
    sim.runTimeStep()
t = time.time() - t
print('esys: %d particles, %d bonds, %d steps in %.3f s: %.3f M bond-updates/s'
      % (len(spheres), n, steps, t, n * steps / t / 1e6))
sim.exit()
