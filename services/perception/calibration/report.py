#!/usr/bin/env python3
"""The confidence on `graspline eval` reports (a quoted glob): reliability bins, the share
within 2 cm / 10 deg at >= 0.5 and the poses there more than 5 cm or 20 deg off; also that
the Rust confidence equals the fitted model (fitted.txt)."""
import json,glob,collections,math,sys
sys.path.insert(0, __import__('os').path.dirname(__file__))
import fit_confidence as fc
rows=[]
for f in sorted(glob.glob(sys.argv[1])):
    rows+=json.load(open(f))['patterns']
print(len(rows),'frames')
est=[p for p in rows if p['estimated']]
print('posed', len(est), '%.3f'%(len(est)/len(rows)))
w=dict(l.split(' = ') for l in open(__import__('os').path.join(__import__('os').path.dirname(__file__), 'fitted.txt')).read().splitlines() if ' = ' in l)
w=[float(w[k]) for k in fc.FEATURES]
mx=max(abs(fc.sigmoid(sum(a*b for a,b in zip(w,fc.features(p['estimate']['evidence']))))-p['confidence']) for p in est)
print('max |python model - rust confidence| = %.2e'%mx)
bins=[i/10 for i in range(11)]
for lo,hi in zip(bins,bins[1:]):
    s=[p for p in est if lo<=p['confidence']<(hi if hi<1 else 1.01)]
    if s:
        g=sum(1 for p in s if p['position_error_m']<=0.02 and p['orientation_error_deg']<=10)/len(s)
        print('[%.1f,%.1f) %5d good %.3f mean %.3f'%(lo,hi,len(s),g,sum(p['confidence'] for p in s)/len(s)))
at=[p for p in est if p['confidence']>=0.5]
g=sum(1 for p in at if p['position_error_m']<=0.02 and p['orientation_error_deg']<=10)/len(at)
gross=[p for p in at if p['position_error_m']>0.05 or p['orientation_error_deg']>20]
print('>=0.5:',len(at),'good %.4f'%g,'gross',len(gross), collections.Counter(p['estimate']['evidence']['path'] for p in gross))
st=[p for p in rows if p.get('posture')=='standing']; ly=[p for p in rows if p.get('posture')=='lying']
print('standing posed %.3f'%(sum(p['estimated'] for p in st)/len(st)), 'lying posed %.3f'%(sum(p['estimated'] for p in ly)/len(ly)), len(st), len(ly))
print('detected %.3f'%(sum(p['detected'] for p in rows)/len(rows)))
