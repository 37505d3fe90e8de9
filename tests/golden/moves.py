"""Lists how far each fitted parameter of the model files in two outputs of
snap.sh moved, in units of its standard error (largest first). Usage:
moves.py BEFORE AFTER."""
import json,sys,glob,os
a,b=sys.argv[1],sys.argv[2]
worst=[]
def walk(x,y,path):
    if isinstance(x,dict) and isinstance(y,dict):
        if 'params' in x and 'stderr' in x and isinstance(x['params'],dict):
            for k,v in x['params'].items():
                se=x['stderr'].get(k)
                w=y['params'].get(k)
                if se and isinstance(v,(int,float)) and isinstance(w,(int,float)) and se==se and se not in (float('inf'),) and se>0:
                    worst.append((abs(v-w)/se, path+'.'+k, v, w, se))
        for k in x:
            if k in y: walk(x[k],y[k],path+'.'+k)
    elif isinstance(x,list) and isinstance(y,list):
        for i,(u,v) in enumerate(zip(x,y)): walk(u,v,path+f'[{i}]')
for f in sorted(glob.glob(a+'/**/*.json',recursive=True)):
    g=b+f[len(a):]
    if not os.path.exists(g): continue
    try: x=json.load(open(f)); y=json.load(open(g))
    except Exception: continue
    walk(x,y,os.path.relpath(f,a))
worst.sort(reverse=True)
for w in worst[:12]: print("%.3e SE  %s  %r -> %r (se %.3g)"%w)
print(len(worst),"parameters with finite SE")
