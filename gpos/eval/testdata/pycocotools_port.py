#!/usr/bin/env python3
"""Line-by-line pure-Python transcription of pycocotools COCOeval (iouType='bbox').

Source: cocodataset/cocoapi PythonAPI/pycocotools/cocoeval.py (evaluate, computeIoU,
evaluateImg, accumulate, summarize) and common/maskApi.c (bbIou), with numpy replaced by lists:
np.argsort(kind='mergesort') -> sorted() (stable), np.searchsorted(side='left') -> bisect_left,
np.spacing(1) -> 2**-52, np.linspace -> the same i * step + start arithmetic.

It is the reference for gpos/eval/coco_map.cc's randomized golden cases
(coco_map_test.cc, CocoMapReferenceTest). No numpy or pycocotools needed.

  python3 pycocotools_port.py check SEED N path/to/driver   # compare a driver on N random cases
  python3 pycocotools_port.py emit SEED COUNT               # print C++ cases for coco_map_test.cc

A driver reads lines "G image cat x y w h area crowd" / "D image cat x y w h score" on stdin
and prints the 12 stats, one per line.
"""
import sys, random, bisect, subprocess

def linspace(a, b, n):
    step = (b - a) / (n - 1)
    y = [i * step + a for i in range(n)]
    y[-1] = b
    return y

iouThrs = linspace(.5, 0.95, 10)
recThrs = linspace(.0, 1.00, 101)
maxDets = [1, 10, 100]
areaRng = [[0 ** 2, 1e5 ** 2], [0 ** 2, 32 ** 2], [32 ** 2, 96 ** 2], [96 ** 2, 1e5 ** 2]]

def bbiou(d, g, crowd):
    w = min(d[2] + d[0], g[2] + g[0]) - max(d[0], g[0])
    if w <= 0: return 0.0
    h = min(d[3] + d[1], g[3] + g[1]) - max(d[1], g[1])
    if h <= 0: return 0.0
    i = w * h
    da = d[2] * d[3]
    u = da if crowd else da + g[2] * g[3] - i
    return i / u

def evaluate(gts, dts):
    imgIds = sorted(set([g['image_id'] for g in gts] + [d['image_id'] for d in dts]))
    catIds = sorted(set(g['category_id'] for g in gts))
    for i, d in enumerate(dts):
        d['area'] = d['bbox'][2] * d['bbox'][3]; d['id'] = i + 1; d['iscrowd'] = 0
    for i, g in enumerate(gts):
        g['id'] = i + 1; g['ignore'] = g['iscrowd']
    _gts = {}; _dts = {}
    for g in gts: _gts.setdefault((g['image_id'], g['category_id']), []).append(g)
    for d in dts: _dts.setdefault((d['image_id'], d['category_id']), []).append(d)
    ious = {}
    for i in imgIds:
        for c in catIds:
            gt = _gts.get((i, c), []); dt = _dts.get((i, c), [])
            dt = sorted(dt, key=lambda d: -d['score'])[:100]
            if not gt or not dt: ious[i, c] = []; continue
            ious[i, c] = [[bbiou(d['bbox'], g['bbox'], g['iscrowd']) for g in gt] for d in dt]
    def evalImg(i, c, aRng, maxDet):
        gt = _gts.get((i, c), []); dt = _dts.get((i, c), [])
        if not gt and not dt: return None
        for g in gt:
            g['_ignore'] = 1 if (g['ignore'] or g['area'] < aRng[0] or g['area'] > aRng[1]) else 0
        gtind = sorted(range(len(gt)), key=lambda k: gt[k]['_ignore'])
        gt = [gt[k] for k in gtind]
        dt = sorted(dt, key=lambda d: -d['score'])[:maxDet]
        iscrowd = [g['iscrowd'] for g in gt]
        io = [[row[k] for k in gtind] for row in ious[i, c]] if ious[i, c] else []
        T = len(iouThrs); G = len(gt); D = len(dt)
        gtm = [[0] * G for _ in range(T)]; dtm = [[0] * D for _ in range(T)]
        gtIg = [g['_ignore'] for g in gt]; dtIg = [[0] * D for _ in range(T)]
        if io:
            for t, thr in enumerate(iouThrs):
                for di, d in enumerate(dt):
                    iou = min([thr, 1 - 1e-10]); m = -1
                    for gi, g in enumerate(gt):
                        if gtm[t][gi] > 0 and not iscrowd[gi]: continue
                        if m > -1 and gtIg[m] == 0 and gtIg[gi] == 1: break
                        if io[di][gi] < iou: continue
                        iou = io[di][gi]; m = gi
                    if m == -1: continue
                    dtIg[t][di] = gtIg[m]; dtm[t][di] = gt[m]['id']; gtm[t][m] = d['id']
        for di, d in enumerate(dt):
            out = d['area'] < aRng[0] or d['area'] > aRng[1]
            for t in range(T):
                dtIg[t][di] = 1 if (dtIg[t][di] or (dtm[t][di] == 0 and out)) else 0
        return dict(dtm=dtm, dtIg=dtIg, gtIg=gtIg, scores=[d['score'] for d in dt])
    K = len(catIds); T = 10; R = 101; A = 4; M = 3
    precision = {}; recall = {}
    for k, c in enumerate(catIds):
        for a, ar in enumerate(areaRng):
            E = [evalImg(i, c, ar, 100) for i in imgIds]
            E = [e for e in E if e is not None]
            if not E: continue
            for m, md in enumerate(maxDets):
                sc = []; refs = []
                for e in E:
                    for di in range(min(md, len(e['scores']))):
                        sc.append(e['scores'][di]); refs.append((e, di))
                order = sorted(range(len(sc)), key=lambda j: -sc[j])
                npig = sum(1 for e in E for g in e['gtIg'] if g == 0)
                if npig == 0: continue
                for t in range(T):
                    tp = 0; fp = 0; rc = []; pr = []
                    for j in order:
                        e, di = refs[j]
                        if not e['dtIg'][t][di]:
                            if e['dtm'][t][di]: tp += 1
                            else: fp += 1
                        rc.append(tp / npig); pr.append(tp / (fp + tp + 2.220446049250313e-16))
                    nd = len(rc)
                    recall[t, k, a, m] = rc[-1] if nd else 0
                    for i in range(nd - 1, 0, -1):
                        if pr[i] > pr[i - 1]: pr[i - 1] = pr[i]
                    q = [0.0] * R
                    for ri, r in enumerate(recThrs):
                        pi = bisect.bisect_left(rc, r)
                        if pi >= nd: break
                        q[ri] = pr[pi]
                    for ri in range(R): precision[t, ri, k, a, m] = q[ri]
    def summ(ap, t_only, a, m):
        vals = []
        for t in range(T):
            if t_only is not None and t != t_only: continue
            for k in range(K):
                if ap:
                    for r in range(R):
                        v = precision.get((t, r, k, a, m), -1)
                        if v > -1: vals.append(v)
                else:
                    v = recall.get((t, k, a, m), -1)
                    if v > -1: vals.append(v)
        return sum(vals) / len(vals) if vals else -1
    return [summ(1, None, 0, 2), summ(1, 0, 0, 2), summ(1, 5, 0, 2), summ(1, None, 1, 2), summ(1, None, 2, 2),
            summ(1, None, 3, 2), summ(0, None, 0, 0), summ(0, None, 0, 1), summ(0, None, 0, 2), summ(0, None, 1, 2),
            summ(0, None, 2, 2), summ(0, None, 3, 2)]

def case(rng):
    gts = []; dts = []
    nimg = rng.randint(1, 4)
    many = rng.random() < 0.15
    for img in range(1, nimg + 1):
        for _ in range(rng.randint(0, 6)):
            s = rng.choice([8, 20, 31, 32, 33, 50, 90, 96, 97, 150])
            w = s + rng.randint(-3, 3); h = s + rng.randint(-3, 3)
            x = rng.randint(0, 300); y = rng.randint(0, 300)
            area = w * h if rng.random() < 0.8 else rng.choice([32 * 32, 96 * 96, 500.0, 5000.0])
            gts.append(dict(image_id=img, category_id=rng.randint(1, 3), bbox=[x, y, w, h], area=area,
                            iscrowd=1 if rng.random() < 0.1 else 0))
        for g in [g for g in gts if g['image_id'] == img]:
            for _ in range(rng.randint(0, 2)):
                x, y, w, h = g['bbox']
                dts.append(dict(image_id=img, category_id=g['category_id'] if rng.random() < 0.9 else rng.randint(1, 4),
                                bbox=[x + rng.randint(-6, 6), y + rng.randint(-6, 6), max(1, w + rng.randint(-6, 6)),
                                      max(1, h + rng.randint(-6, 6))], score=rng.choice([0.1, 0.3, 0.5, 0.5, 0.7, 0.9, rng.random()])))
        for _ in range(rng.randint(0, 4) + (110 if many else 0)):
            dts.append(dict(image_id=img, category_id=rng.randint(1, 3),
                            bbox=[rng.randint(0, 300), rng.randint(0, 300), rng.randint(1, 120), rng.randint(1, 120)],
                            score=rng.choice([0.2, 0.5, 0.8, rng.random()])))
    return gts, dts


def to_text(gts, dts):
    text = ''.join('G %d %d %r %r %r %r %r %d\n' % (g['image_id'], g['category_id'], *g['bbox'], g['area'], g['iscrowd']) for g in gts)
    return text + ''.join('D %d %d %r %r %r %r %r\n' % (d['image_id'], d['category_id'], *d['bbox'], d['score']) for d in dts)


def check(seed, n, driver):
    rng = random.Random(seed)
    bad = 0
    for trial in range(n):
        gts, dts = case(rng)
        if not gts and not dts:
            continue
        out = subprocess.run([driver], input=to_text(gts, dts), capture_output=True, text=True).stdout.split()
        want = evaluate([dict(g) for g in gts], [dict(d) for d in dts])
        got = [float(v) for v in out] if out and out[0] != 'ERR' else None
        if got is None or len(got) != 12 or any(abs(a - b) > 1e-12 for a, b in zip(got, want)):
            bad += 1
            if bad < 4:
                print('MISMATCH trial', trial, '\nwant', want, '\ngot ', out)
    print('trials', n, 'mismatches', bad)
    return bad == 0


def emit(seed, count):
    rng = random.Random(seed)
    picked = 0
    while picked < count:
        gts, dts = case(rng)
        if not (6 <= len(gts) <= 12 and 8 <= len(dts) <= 20):
            continue
        stats = evaluate([dict(g) for g in gts], [dict(d) for d in dts])
        if sum(1 for v in stats if v == -1) > 3:
            continue
        picked += 1
        print('    {// seed %d, case %d' % (seed, picked))
        print('     {' + ', '.join('{%d, %d, %r, %r, %r, %r, %r, %s}' % (g['image_id'], g['category_id'], *g['bbox'], float(g['area']), 'true' if g['iscrowd'] else 'false') for g in gts) + '},')
        print('     {' + ', '.join('{%d, %d, %r, %r, %r, %r, %r}' % (d['image_id'], d['category_id'], *d['bbox'], d['score']) for d in dts) + '},')
        print('     {' + ', '.join('%.17g' % v for v in stats) + '}},')


if __name__ == '__main__':
    if len(sys.argv) >= 5 and sys.argv[1] == 'check':
        sys.exit(0 if check(int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]) else 1)
    elif len(sys.argv) >= 4 and sys.argv[1] == 'emit':
        emit(int(sys.argv[2]), int(sys.argv[3]))
    else:
        print(__doc__)
        sys.exit(2)
