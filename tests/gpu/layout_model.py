#!/usr/bin/env python3
"""A model of the index algebra of the CUDA backend's in-place streaming (engine/cuda/inplace.cuh) and of
its device cluster labelling (engine/cuda/clusters.cu), run on the CPU (no GPU needed): it mirrors the slot
functions and the two-level labelling and checks them against the reference schemes.

AA streaming (docs/cuda.md "In-place streaming"): on small lattices (D3Q19, D3Q7, D3Q15; periodic and wall
axes, axes of 1 and 2 cells, 25 % random solid cells) a nonlinear per-cell map stands in for the collision;
k steps of the A/B pull with bounce-back (the CPU's scheme) and k steps in place from the EVEN layout, then
the swaps back to the CPU's layout, must give identical values (exact: every value moved is a copy). Also
asserted: each slot a step reads belongs to one cell, each cell writes exactly the slots it read, each slot
pair of the link swap has one owner.

Clusters: on random grids (1..6 cells per axis, random periodic axes and membership) the device scheme
(lock-free union of the non-periodic edges in a random order, periodic-face edges between parts,
displacement union-find over parts) must give the labels (same numbering) and spans of the CPU flood fill
(engine/observe/clusters.c, ported). Exit 0 when all agree, 1 otherwise."""
import sys

import numpy as np

rng = np.random.default_rng(int(sys.argv[1]) if len(sys.argv) > 1 else 1)
NX, NY, NZ = 6, 5, 4
per = [True, True, False]

# ---- AA streaming ----
e19=[(0,0,0),(1,0,0),(-1,0,0),(0,1,0),(0,-1,0),(0,0,1),(0,0,-1),(1,1,0),(-1,-1,0),(1,-1,0),(-1,1,0),(1,0,1),(-1,0,-1),(1,0,-1),(-1,0,1),(0,1,1),(0,-1,-1),(0,1,-1),(0,-1,1)]
e7=e19[:7]
e15=[(0,0,0),(1,0,0),(-1,0,0),(0,1,0),(0,-1,0),(0,0,1),(0,0,-1),(1,1,1),(-1,-1,-1),(1,1,-1),(-1,-1,1),(1,-1,1),(-1,1,-1),(-1,1,1),(1,-1,-1)]
def opp(a): return 0 if a==0 else (a+1 if a&1 else a-1)
def wrap(d,i):
    global NX,NY,NZ,per
    nd=[NX,NY,NZ][d]
    if i<0: return i+nd if per[d] else -1
    if i>=nd: return i-nd if per[d] else -1
    return i
def run(E, solid):
    Q=len(E); n=NX*NY*NZ
    cells=[(x,y,z) for z in range(NZ) for y in range(NY) for x in range(NX)]
    idx=lambda x,y,z: x+NX*(y+NY*z)
    def link(c,a):  # cell x - e_a: (status, s)
        x,y,z=cells[c]; ex,ey,ez=E[a]
        sx,sy,sz=wrap(0,x-ex),wrap(1,y-ey),wrap(2,z-ez)
        if sx<0 or sy<0 or sz<0: return 1,None
        s=idx(sx,sy,sz)
        return (2 if solid[s] else 0), s
    def slot(c,a,layout):
        if layout=='ODD': return a*n+c
        if a==0: return c
        st,s=link(c,a)
        if st!=0: return a*n+c
        return opp(a)*n+s
    # "collision": a nonlinear per-cell map, same on both paths
    W=rng.standard_normal((Q,Q))
    def collide(f): return np.tanh(W@f)+0.1*f
    fluid=[c for c in range(n) if not solid[c]]
    # A/B
    A=rng.standard_normal(Q*n)  # canonical post-collision
    AA=A.copy()
    # enter: local swap CANON->EVEN
    def local_swap(buf):
        for c in range(n):
            for a in range(1,Q,2):
                buf[a*n+c],buf[(a+1)*n+c]=buf[(a+1)*n+c],buf[a*n+c]
    def link_swap(buf):
        touched=set()
        for c in fluid:
            for a in range(1,Q,2):
                st,s=link(c,opp(a))
                if st!=0: continue
                i,j=opp(a)*n+c,a*n+s
                assert i not in touched and j not in touched; touched.add(i); touched.add(j)
                buf[i],buf[j]=buf[j],buf[i]
    local_swap(AA); layout='EVEN'
    steps=int(rng.integers(1,6))
    for t in range(steps):
        # A/B: pull
        B=A.copy()
        for c in fluid:
            f=np.array([A[a*n+c] if a==0 else (A[opp(a)*n+c] if link(c,a)[0]!=0 else A[a*n+link(c,a)[1]]) for a in range(Q)])
            g=collide(f)
            for a in range(Q): B[a*n+c]=g[a]
        A=B
        # AA in place, with ownership check
        owner={}
        new=AA.copy()
        reads={}
        for c in fluid:
            sl=[slot(c,a,layout) for a in range(Q)]
            for s_ in sl:
                assert owner.setdefault(s_,c)==c, "slot shared"
            f=np.array([AA[s_] for s_ in sl])
            g=collide(f)
            wr=[slot(c,opp(a),layout) for a in range(Q)]
            assert set(wr)==set(sl)
            for a in range(Q): new[wr[a]]=g[a]
        AA=new
        layout='ODD' if layout=='EVEN' else 'EVEN'
    # canonical
    C=AA.copy()
    if layout=='ODD': link_swap(C)
    local_swap(C)
    ok=all(np.array_equal(C[a*n+c:a*n+c+1],A[a*n+c:a*n+c+1]) for c in fluid for a in range(Q))
    return ok, steps, layout

# ---- clusters ----
def uf_find(par,d,i):
    acc=np.zeros(3,int); r=i
    while par[r]!=r: acc+=d[r]; r=par[r]
    rem=acc.copy(); j=i
    while par[j]!=j:
        nx=par[j]; dj=d[j].copy(); par[j]=r; d[j]=rem.copy(); rem-=dj; j=nx
    return r,acc
def uf_union(par,d,wrap,a,b,e):
    ra,da=uf_find(par,d,a); rb,db=uf_find(par,d,b)
    if ra==rb:
        for k in range(3):
            if da[k]+e[k]!=db[k]: wrap[ra]|=1<<k
        return
    par[rb]=ra; d[rb]=da+e-db; wrap[ra]|=wrap[rb]
def cpu(inph,dims,per):
    nx,ny,nz=dims; n=nx*ny*nz
    par=list(range(n)); d=np.zeros((n,3),int); wrap=[0]*n
    for z in range(nz):
     for y in range(ny):
      for x in range(nx):
        i=x+nx*(y+ny*z)
        if not inph[i]: continue
        c=[x,y,z]
        for a in range(3):
            cc=c[:]; e=np.zeros(3,int); cc[a]+=1
            if cc[a]==dims[a]:
                if not per[a]: continue
                cc[a]=0; e[a]=1
            j=cc[0]+nx*(cc[1]+ny*cc[2])
            if j==i:
                r,_=uf_find(par,d,i); wrap[r]|=1<<a; continue
            if inph[j]: uf_union(par,d,wrap,i,j,e)
    lab=[-1]*n; rid={}; cnt=0
    for i in range(n):
        if not inph[i]: continue
        r,_=uf_find(par,d,i)
        if r not in rid: rid[r]=cnt; cnt+=1
        lab[i]=rid[r]
    spans=[0]*cnt
    for i in range(n):
        if lab[i]>=0 and par[i]==i: spans[lab[i]]|=wrap[i]
    return lab,spans
def gpu(inph,dims,per):
    nx,ny,nz=dims; n=nx*ny*nz; st=[1,nx,nx*ny]
    parent=[i if inph[i] else -1 for i in range(n)]
    def find(a):
        while parent[a]!=a: a=parent[a]
        return a
    def union(a,b):
        while True:
            a=find(a); b=find(b)
            if a==b: return
            if a>b: a,b=b,a
            old=parent[b]; parent[b]=min(old,a)
            if old==b: return
            b=old
    order=list(range(n)); rng.shuffle(order)
    for c in order:
        if parent[c]<0: continue
        x,y,z=c%nx,(c//nx)%ny,c//(nx*ny); co=[x,y,z]
        for a in range(3):
            if co[a]+1>=dims[a]: continue
            j=c+st[a]
            if parent[j]>=0: union(c,j)
    for c in range(n):
        if parent[c]>=0: parent[c]=find(c)
    keys=set()
    for c in range(n):
        r=parent[c]
        if r<0: continue
        x,y,z=c%nx,(c//nx)%ny,c//(nx*ny); co=[x,y,z]
        for a in range(3):
            if not per[a] or co[a]!=dims[a]-1: continue
            j=c-co[a]*st[a]
            if parent[j]<0: continue
            keys.add((r<<33)|(parent[j]<<2)|a)
    roots=sorted(c for c in range(n) if parent[c]==c)
    pos={r:k for k,r in enumerate(roots)}; m=len(roots)
    par=list(range(m)); d=np.zeros((m,3),int); wrap=[0]*m
    for k in sorted(keys):
        ra=k>>33; rb=(k>>2)&0x7fffffff; ax=k&3
        e=np.zeros(3,int); e[ax]=1
        uf_union(par,d,wrap,pos[ra],pos[rb],e)
    fid=[-1]*m; ids=[0]*m; cnt=0
    for k in range(m):
        r,_=uf_find(par,d,k)
        if fid[r]<0: fid[r]=cnt; cnt+=1
        ids[k]=fid[r]
    spans=[0]*cnt
    for k in range(m):
        if par[k]==k: spans[ids[k]]|=wrap[k]
    lab=[ids[pos[parent[c]]] if parent[c]>=0 else -1 for c in range(n)]
    return lab,spans

def main():
    global NX, NY, NZ, per
    allok = True
    for dims, p in (((6, 5, 4), [True, True, False]), ((2, 1, 3), [True, True, True]), ((3, 4, 2), [False, True, False])):
        NX, NY, NZ = dims
        per = p
        for E, name in ((e19, "D3Q19"), (e7, "D3Q7"), (e15, "D3Q15")):
            solid = rng.random(NX * NY * NZ) < 0.25
            ok, steps, lay = run(E, solid)
            print("AA %s %s periodic %s: %d steps, ended %s, canonical == A/B: %s" % (name, dims, p, steps, lay, ok))
            allok &= ok
    for t in range(40):
        dims = [int(rng.integers(1, 7)) for _ in range(3)]
        pp = [bool(rng.integers(0, 2)) for _ in range(3)]
        n = dims[0] * dims[1] * dims[2]
        inph = list(rng.random(n) < rng.uniform(0.3, 0.8))
        a = cpu(inph, dims, pp)
        b = gpu(inph, dims, pp)
        if a != b:
            print("clusters MISMATCH", dims, pp, a, b)
            allok = False
    print("clusters: 40 random grids compared")
    print("PASS" if allok else "FAIL")
    return 0 if allok else 1


if __name__ == "__main__":
    sys.exit(main())
