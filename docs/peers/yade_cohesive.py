# Yade (CohFrictMat / Law2_ScGeom6D_CohFrictPhys_CohesionMoment) on a packing written by
# `cargo run --release -p dem-exp --example peer_export -- N DIR`: the same spheres and the
# same bonds (created by hand, no collider afterwards, so no other interaction appears),
# cohesion and moments on, strengths out of reach, one face pulled.
# Run from DIR:  yade -n -x PATH/TO/docs/peers/yade_cohesive.py   (prints bond-updates
# per second)
import os
import sys
import time

# peer_sample.py sits beside this script.
sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
import peer_sample

params, spheres, bonds = peer_sample.read()

mat = O.materials.append(CohFrictMat(young=600e9, poisson=0.25, density=2500.0,
                                     frictionAngle=0.0, isCohesive=True,
                                     normalCohesion=1e30, shearCohesion=1e30,
                                     momentRotationLaw=True, alphaKr=2.0, alphaKtw=2.0))
for x, y, z, r in spheres:
    O.bodies.append(sphere((x, y, z), r, material=mat))
O.engines = [
    ForceResetter(),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=2.0)],
                    [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True)],
                    [Law2_ScGeom6D_CohFrictPhys_CohesionMoment(always_use_moment_law=True)]),
    NewtonIntegrator(damping=0.2),
]
for i, j in bonds:
    createInteraction(i, j)
zhi = params['zhi'] - 2.0 * params['rmax']
for b in O.bodies:
    if b.state.pos[2] > zhi:
        b.state.blockedDOFs = 'xyzXYZ'
        b.state.vel = (0.0, 0.0, 1e-4 * (params['zhi'] - params['zlo']) / (1000 * params['dt']))
O.dt = params['dt']
n = len(bonds)
O.run(20, True)
steps = max(20, int(4e6 / n))
t = time.time()
O.run(steps, True)
t = time.time() - t
print('yade: %d bodies, %d interactions, %d steps in %.3f s: %.3f M bond-updates/s'
      % (len(O.bodies), len(O.interactions), steps, t, n * steps / t / 1e6))
