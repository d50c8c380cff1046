# Mean squared free-surface chord over a revolution at a fixed area fraction m
# for regular polygons resting on a flat side (pure Python, no dependencies):
# the base of the avalanching wedge, whose area is ~ chord^2 * delta / 4.
# Usage: python3 chord.py SIDES   (tests/bench/README.md "Pentagon maxima")
import math, sys
def poly(n, rot=0.0):
    return [(math.cos(-math.pi/2+math.pi/n+2*math.pi*i/n+rot), math.sin(-math.pi/2+math.pi/n+2*math.pi*i/n+rot)) for i in range(n)]
def area(P):
    return 0.5*abs(sum(P[i][0]*P[(i+1)%len(P)][1]-P[(i+1)%len(P)][0]*P[i][1] for i in range(len(P)))) if len(P)>=3 else 0
def below(P,h):
    out=[]; n=len(P)
    for i in range(n):
        p,q=P[i],P[(i+1)%n]
        if p[1]<=h: out.append(p)
        if (p[1]-h)*(q[1]-h)<0:
            t=(h-p[1])/(q[1]-p[1]); out.append((p[0]+t*(q[0]-p[0]),h))
    return out
def chord(P,h):
    xs=[]; n=len(P)
    for i in range(n):
        p,q=P[i],P[(i+1)%n]
        if (p[1]-h)*(q[1]-h)<0: xs.append(p[0]+(h-p[1])/(q[1]-p[1])*(q[0]-p[0]))
    return max(xs)-min(xs) if len(xs)>=2 else 0
def level_for(P,m):
    A=area(P); lo=min(p[1] for p in P); hi=max(p[1] for p in P)
    for _ in range(50):
        mid=0.5*(lo+hi)
        if area(below(P,mid))<m*A: lo=mid
        else: hi=mid
    return 0.5*(lo+hi)
n=int(sys.argv[1]); f=0.60
while f<0.96:
    P=poly(n); lo=min(p[1] for p in P); hi=max(p[1] for p in P)
    m=area(below(P,lo+f*(hi-lo)))/area(P)
    c2=0; K=120
    for j in range(K):
        Q=poly(n,2*math.pi/n*j/K); c2+=chord(Q,level_for(Q,m))**2/K
    print("f=%.2f m=%.4f <chord^2>=%.5f"%(f,m,c2)); f+=0.02
