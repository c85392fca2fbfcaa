# What `cargo run --release -p dem-exp --example peer_export -- N DIR` writes into DIR, read
# back for the Yade and ESyS-Particle scripts (LAMMPS reads the same two files itself):
# params.in, LAMMPS `variable NAME equal VALUE` lines (stiffnesses, time step, extent), and
# data.lmp, atoms `id type molecule diameter density x y z` and bonds `id type i j` (1-based).


def read(directory='.'):
    """The parameters (a dict), the spheres [(x, y, z, radius)] and the bonds [(i, j)],
    0-based, from the peer_export files in `directory`."""
    params = {}
    for line in open(directory + '/params.in'):
        _, name, _, value = line.split()
        params[name] = float(value)
    lines = open(directory + '/data.lmp').read().split('\n')
    atoms_at = next(i for i, l in enumerate(lines) if l.startswith('Atoms'))
    bonds_at = next(i for i, l in enumerate(lines) if l.startswith('Bonds'))
    spheres = [(float(a[4]), float(a[5]), float(a[6]), 0.5 * float(a[3]))
               for a in (l.split() for l in lines[atoms_at + 2:bonds_at] if l.strip())]
    bonds = [(int(b[2]) - 1, int(b[3]) - 1)
             for b in (l.split() for l in lines[bonds_at + 2:] if l.strip())]
    return params, spheres, bonds
