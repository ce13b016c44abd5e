#!/usr/bin/env python3
"""Import cycles between the modules of each crate (ARCHITECTURE.md, "Invariants").

    scripts/module-cycles.py crates/pairdrag-core crates/pairdrag-report ...

Builds each crate's module graph from the `crate::` and `super::` paths in its sources
(outside comment lines and `#[cfg(test)]` modules and `tests.rs` files), leaving out the edges
between a module and its own parent or children, and prints the strongly connected
components of more than one module: none, when the crate has no cycle.
"""
import os, re, sys
def modname(root, path):
    rel=os.path.relpath(path, root)[:-3]
    parts=rel.split(os.sep)
    if parts[-1] in ('mod','lib','main'): parts=parts[:-1]
    return tuple(parts)
def strip_tests(src):
    i=src.find('#[cfg(test)]')
    return src if i<0 else src[:i]
for crate in sys.argv[1:]:
    root=os.path.join(crate,'src'); mods={}
    for d,_,fs in os.walk(root):
        for f in fs:
            if f.endswith('.rs') and f!='tests.rs':
                mods[modname(root,os.path.join(d,f))]=strip_tests(open(os.path.join(d,f)).read())
    edges={m:set() for m in mods}
    for m,src in mods.items():
        src='\n'.join(l for l in src.split('\n') if not l.strip().startswith('//'))
        for mm in re.finditer(r'\b(crate|super)::([a-z_][a-z0-9_]*)(?:::([a-z_][a-z0-9_]*))?', src):
            kind,a,b=mm.groups()
            if kind=='crate': base=()
            else: base=m[:-1] if not os.path.basename('/'.join(m)) in ('',) else m[:-1]
            for cand in ([base+(a,b)] if b else [])+[base+(a,)]:
                if cand in mods and cand!=m:
                    # ignore parent/child
                    if cand[:len(m)]==m or m[:len(cand)]==cand: break
                    edges[m].add(cand); break
    # find cycles (SCC)
    idx={};low={};st=[];on=set();res=[];c=[0]
    def sc(v):
        idx[v]=low[v]=c[0];c[0]+=1;st.append(v);on.add(v)
        for w in edges[v]:
            if w not in idx: sc(w);low[v]=min(low[v],low[w])
            elif w in on: low[v]=min(low[v],idx[w])
        if low[v]==idx[v]:
            comp=[]
            while True:
                w=st.pop();on.discard(w);comp.append(w)
                if w==v:break
            if len(comp)>1: res.append(comp)
    sys.setrecursionlimit(10000)
    for v in mods:
        if v not in idx: sc(v)
    print(crate, 'cycles:', ['<->'.join('::'.join(x) for x in comp) for comp in res] or 'none')
