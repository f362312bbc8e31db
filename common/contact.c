/*
 * contact.c: where two solids touch, as a contact manifold: a normal, and up to four points
 * with their depths. Box against box is the separating-axis test over the 15 axes (the six
 * face normals and the nine edge cross products) that keeps the axis of least penetration;
 * on a face axis the nearest face of the other box (the incident face) is clipped against the
 * side planes of the reference face (Sutherland-Hodgman), and the clipped points below the
 * reference face are the contact polygon; on an edge axis the two closest edges give one
 * point. This is the scheme of ODE's dBoxBox and Box2D's polygon collider, written here for
 * our boxes: a 20 m beam on a 1 m pier touches at the pier's four top corners, a module on a
 * narrower trailer bed where their edges cross, neither of which is a corner of the beam or
 * the module. Polygons of more than four points are reduced to the four that span the
 * largest area (the deepest first), so a pair never holds more than SIM_CONTACT_PER_PAIR
 * points and the number of friction anchors a body can need is known when a scenario loads.
 *
 * Pure geometry: no state, no allocation, deterministic.
 */
#include "sim_local.h"

static double half_k(const sim_obb *b, int k)
{
    return k == 0 ? b->h.x : k == 1 ? b->h.y : b->h.z;
}

/* (k + 1) % 3 and (k + 2) % 3, which the edge axes' loops would otherwise divide for. */
static const int next1[3] = {1, 2, 0}, next2[3] = {2, 0, 1};

static double radius_along(const sim_obb *b, vec3 axis)
{
    return b->h.x * fabs(v3dot(b->ax[0], axis)) + b->h.y * fabs(v3dot(b->ax[1], axis)) +
           b->h.z * fabs(v3dot(b->ax[2], axis));
}

/* A vertex of the incident face in the reference face's frame: c[0] and c[1] along its two
 * side axes, c[2] along its outward normal, all from the face's centre. */
typedef struct {
    double c[3];
} face_pt;

/* Keeps the part of polygon in (n points) where s * c[k] <= lim (s = +-1); returns the count.
 * In the face's own coordinates each side plane is one coordinate against a constant, so a
 * vertex's distance is a subtraction, not a dot product, and a crossing is exactly on it. */
#define CLIP_MAX 16 /* a quad clipped by four planes has at most 8 vertices; room for rounding */
static int clip_side(const face_pt *in, int n, int k, double s, double lim, face_pt *out)
{
    if (n <= 0)
        return 0;
    double d[CLIP_MAX];
    for (int i = 0; i < n; i++)
        d[i] = s * in[i].c[k] - lim;
    int m = 0;
    for (int i = 0; i < n && m < CLIP_MAX - 1; i++) {
        int j = i + 1 < n ? i + 1 : 0;
        double dp = d[i], dq = d[j];
        if (dp <= 0)
            out[m++] = in[i];
        if ((dp < 0 && dq > 0) || (dp > 0 && dq < 0)) {
            double f = dp / (dp - dq);
            face_pt *o = &out[m++];
            for (int c = 0; c < 3; c++)
                o->c[c] = in[i].c[c] + (in[j].c[c] - in[i].c[c]) * f;
            o->c[k] = s * lim;
        }
    }
    return m;
}

static double tri_area2(vec3 a, vec3 b, vec3 c)
{
    return v3len(v3cross(v3sub(b, a), v3sub(c, a)));
}

/* Reduces m to the deepest point, the one farthest from it, the one that spans the largest
 * triangle with those, and the one that adds most area outside that triangle. */
static void reduce(sim_manifold *m)
{
    if (m->np <= SIM_CONTACT_PER_PAIR)
        return;
    int pick[4], used[SIM_MANIFOLD_MAX] = {0};
    int k = 0;
    for (int i = 1; i < m->np; i++)
        if (m->depth[i] > m->depth[k])
            k = i;
    pick[0] = k;
    used[k] = 1;
    for (int s = 1; s < 4; s++) {
        int best = -1;
        double bv = -1;
        for (int i = 0; i < m->np; i++) {
            if (used[i])
                continue;
            double v;
            if (s == 1)
                v = v3len(v3sub(m->p[i], m->p[pick[0]]));
            else if (s == 2)
                v = tri_area2(m->p[pick[0]], m->p[pick[1]], m->p[i]);
            else
                v = tri_area2(m->p[pick[0]], m->p[pick[1]], m->p[i]) +
                    tri_area2(m->p[pick[1]], m->p[pick[2]], m->p[i]) +
                    tri_area2(m->p[pick[2]], m->p[pick[0]], m->p[i]) -
                    tri_area2(m->p[pick[0]], m->p[pick[1]], m->p[pick[2]]);
            if (v > bv) {
                bv = v;
                best = i;
            }
        }
        pick[s] = best;
        used[best] = 1;
    }
    vec3 p[4];
    double d[4];
    for (int s = 0; s < 4; s++) {
        p[s] = m->p[pick[s]];
        d[s] = m->depth[pick[s]];
    }
    for (int s = 0; s < 4; s++) {
        m->p[s] = p[s];
        m->depth[s] = d[s];
    }
    m->np = 4;
}

/* The face case: ref's face along +-ax[k] (outward normal nref, towards inc) against the face
 * of inc that faces it most squarely. Points are put midway between the two surfaces. */
static void face_contact(const sim_obb *ref, int k, vec3 nref, const sim_obb *inc, sim_manifold *m)
{
    vec3 rc = v3madd(ref->c, nref, half_k(ref, k));
    int u = (k + 1) % 3, v = (k + 2) % 3;
    vec3 au = ref->ax[u], av = ref->ax[v];
    int j = 0;
    double bj = -1;
    for (int i = 0; i < 3; i++) {
        double a = fabs(v3dot(inc->ax[i], nref));
        if (a > bj) {
            bj = a;
            j = i;
        }
    }
    double sj = v3dot(inc->ax[j], nref) > 0 ? -1.0 : 1.0;
    vec3 ic = v3madd(inc->c, inc->ax[j], sj * half_k(inc, j));
    vec3 e1 = v3scale(inc->ax[(j + 1) % 3], half_k(inc, (j + 1) % 3));
    vec3 e2 = v3scale(inc->ax[(j + 2) % 3], half_k(inc, (j + 2) % 3));
    /* The incident face's centre and half sides in the reference face's frame (u, v, n):
     * its corners are then sums, and the clipping below works on coordinates. */
    vec3 dc = v3sub(ic, rc);
    double c0[3] = {v3dot(dc, au), v3dot(dc, av), v3dot(dc, nref)};
    double f1[3] = {v3dot(e1, au), v3dot(e1, av), v3dot(e1, nref)};
    double f2[3] = {v3dot(e2, au), v3dot(e2, av), v3dot(e2, nref)};
    static const double s1[4] = {1, -1, -1, 1}, s2[4] = {1, 1, -1, -1};
    face_pt a[CLIP_MAX], b[CLIP_MAX];
    for (int i = 0; i < 4; i++)
        for (int c = 0; c < 3; c++)
            a[i].c[c] = c0[c] + s1[i] * f1[c] + s2[i] * f2[c];
    int n = 4;
    double lim[2] = {half_k(ref, u), half_k(ref, v)};
    /* The four side planes in turn; a side the polygon lies wholly within leaves it as it
     * is (a beam across a narrow pier is clipped along its length only). */
    face_pt *cur = a, *nxt = b;
    for (int side = 0; side < 4; side++) {
        int k2 = side >> 1;
        double sg = side & 1 ? -1.0 : 1.0;
        int inside = 1;
        for (int i = 0; i < n && inside; i++)
            inside = sg * cur[i].c[k2] <= lim[k2];
        if (inside)
            continue;
        n = clip_side(cur, n, k2, sg, lim[k2], nxt);
        face_pt *t = cur;
        cur = nxt;
        nxt = t;
    }
    m->np = 0;
    for (int i = 0; i < n && m->np < SIM_MANIFOLD_MAX; i++) {
        double depth = -cur[i].c[2];
        if (depth <= 0)
            continue;
        /* midway between the two surfaces: half the depth above the incident point */
        vec3 p = v3madd(v3madd(rc, au, cur[i].c[0]), av, cur[i].c[1]);
        m->p[m->np] = v3madd(p, nref, -0.5 * depth);
        m->depth[m->np] = depth;
        m->np++;
    }
}

/* Closest points of the segments p + s d (|s| <= hp) and q + t e (|t| <= hq); returns their
 * midpoint. */
static vec3 edge_midpoint(vec3 p, vec3 d, double hp, vec3 q, vec3 e, double hq)
{
    vec3 r = v3sub(p, q);
    double b = v3dot(d, e), c = v3dot(d, r), f = v3dot(e, r);
    double den = 1.0 - b * b;
    double s = den > 1e-12 ? (b * f - c) / den : 0.0;
    s = sim_clamp(s, -hp, hp);
    double t = sim_clamp(b * s + f, -hq, hq);
    s = sim_clamp(b * t - c, -hp, hp);
    return v3scale(v3add(v3madd(p, d, s), v3madd(q, e, t)), 0.5);
}

/* The edge case: a's edge along ax[ia] nearest b against b's along ax[ib] nearest a, n from
 * b towards a, depth along it; one point midway between the edges. */
static void edge_contact(const sim_obb *a, int ia, const sim_obb *b, int ib, vec3 n, double depth,
                         sim_manifold *m)
{
    vec3 pa = a->c, pb = b->c;
    for (int k = 0; k < 3; k++) {
        if (k != ia)
            pa = v3madd(pa, a->ax[k], (v3dot(a->ax[k], n) > 0 ? -1.0 : 1.0) * half_k(a, k));
        if (k != ib)
            pb = v3madd(pb, b->ax[k], (v3dot(b->ax[k], n) > 0 ? 1.0 : -1.0) * half_k(b, k));
    }
    m->p[0] = edge_midpoint(pa, a->ax[ia], half_k(a, ia), pb, b->ax[ib], half_k(b, ib));
    m->depth[0] = depth;
    m->np = 1;
}

int sim_contact_box_box_edge(const sim_obb *a, int ia, const sim_obb *b, int ib, sim_manifold *m)
{
    m->np = 0;
    m->ref = 3;
    m->ref_axis = 3 * ia + ib;
    vec3 l = v3cross(a->ax[ia], b->ax[ib]);
    double l2 = v3dot(l, l);
    if (!(l2 > 1e-12))
        return 0;
    vec3 n = v3scale(l, 1.0 / sqrt(l2));
    vec3 d = v3sub(a->c, b->c);
    if (v3dot(n, d) < 0)
        n = v3scale(n, -1);
    double depth = radius_along(a, n) + radius_along(b, n) - v3dot(d, n);
    if (!(depth > 0))
        return 0;
    m->n = n;
    edge_contact(a, ia, b, ib, n, depth, m);
    return 1;
}

int sim_contact_overlap(const sim_obb *a, const sim_obb *b)
{
    vec3 d = v3sub(a->c, b->c);
    if (v3dot(d, d) > (a->r + b->r) * (a->r + b->r))
        return 0;
    double R[3][3], AR[3][3], t[3];
    const double ha[3] = {a->h.x, a->h.y, a->h.z}, hb[3] = {b->h.x, b->h.y, b->h.z};
    for (int i = 0; i < 3; i++) {
        t[i] = v3dot(d, a->ax[i]);
        for (int j = 0; j < 3; j++) {
            R[i][j] = v3dot(a->ax[i], b->ax[j]);
            AR[i][j] = fabs(R[i][j]) + 1e-12;
        }
    }
    for (int i = 0; i < 3; i++)
        if (fabs(t[i]) > ha[i] + hb[0] * AR[i][0] + hb[1] * AR[i][1] + hb[2] * AR[i][2])
            return 0;
    for (int j = 0; j < 3; j++)
        if (fabs(t[0] * R[0][j] + t[1] * R[1][j] + t[2] * R[2][j]) >
            ha[0] * AR[0][j] + ha[1] * AR[1][j] + ha[2] * AR[2][j] + hb[j])
            return 0;
    for (int i = 0; i < 3; i++) {
        int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
        for (int j = 0; j < 3; j++) {
            int j1 = (j + 1) % 3, j2 = (j + 2) % 3;
            if (fabs(t[i2] * R[i1][j] - t[i1] * R[i2][j]) >
                ha[i1] * AR[i2][j] + ha[i2] * AR[i1][j] + hb[j1] * AR[i][j2] + hb[j2] * AR[i][j1])
                return 0;
        }
    }
    return 1;
}

int sim_contact_box_box(const sim_obb *a, const sim_obb *b, sim_manifold *m)
{
    m->np = 0;
    m->ref = 0;
    vec3 d = v3sub(a->c, b->c);
    if (v3dot(d, d) > (a->r + b->r) * (a->r + b->r))
        return 0;
    /* In a's frame (Gottschalk's OBB test): R[i][j] = a_i . b_j, t = d in a's axes, so each
     * axis costs a few products instead of two projections of both boxes. */
    double R[3][3], AR[3][3], t[3];
    const double ha[3] = {a->h.x, a->h.y, a->h.z}, hb[3] = {b->h.x, b->h.y, b->h.z};
    for (int i = 0; i < 3; i++) {
        t[i] = v3dot(d, a->ax[i]);
        for (int j = 0; j < 3; j++) {
            R[i][j] = v3dot(a->ax[i], b->ax[j]);
            AR[i][j] = fabs(R[i][j]) + 1e-12;
        }
    }
    double best = INFINITY;
    int kind = -1, ia = 0, ib = 0; /* 0: a's face ia, 1: b's face ib, 2: edges ia x ib */
    for (int i = 0; i < 3; i++) {
        double rb = hb[0] * AR[i][0] + hb[1] * AR[i][1] + hb[2] * AR[i][2];
        double pen = ha[i] + rb - fabs(t[i]);
        if (pen < 0)
            return 0;
        if (pen < best) {
            best = pen;
            kind = 0;
            ia = i;
        }
    }
    for (int j = 0; j < 3; j++) {
        double ra = ha[0] * AR[0][j] + ha[1] * AR[1][j] + ha[2] * AR[2][j];
        double tj = t[0] * R[0][j] + t[1] * R[1][j] + t[2] * R[2][j];
        double pen = ra + hb[j] - fabs(tj);
        if (pen < 0)
            return 0;
        if (pen < best) {
            best = pen;
            kind = 1;
            ib = j;
        }
    }
    /* An edge axis wins only when clearly shallower than every face axis, so a box lying flat
     * keeps its face contact through rounding (ODE and Box2D bias the same way). */
    double face_best = best;
    for (int i = 0; i < 3; i++) {
        int i1 = next1[i], i2 = next2[i];
        for (int j = 0; j < 3; j++) {
            int j1 = next1[j], j2 = next2[j];
            /* L = a_i x b_j, |L| = sqrt(1 - R_ij^2); parallel edges give no axis. */
            double l2 = 1.0 - R[i][j] * R[i][j];
            if (l2 < 1e-12)
                continue;
            double ra = ha[i1] * AR[i2][j] + ha[i2] * AR[i1][j];
            double rb = hb[j1] * AR[i][j2] + hb[j2] * AR[i][j1];
            double tl = t[i2] * R[i1][j] - t[i1] * R[i2][j];
            /* pen = num / |L|: its sign is num's, and it can win only when num^2 < thr^2 |L|^2,
             * so the root and the division are taken for a winner alone. */
            double num = ra + rb - fabs(tl);
            if (num < 0)
                return 0;
            double thr = 0.95 * face_best - 1e-5;
            if (best < thr)
                thr = best;
            if (!(thr > 0) || !(num * num < thr * thr * l2))
                continue;
            double pen = num * (1.0 / sqrt(l2));
            if (pen < 0.95 * face_best - 1e-5 && pen < best) {
                best = pen;
                kind = 2;
                ia = i;
                ib = j;
            }
        }
    }
    vec3 n = kind == 0 ? a->ax[ia] : kind == 1 ? b->ax[ib] : v3norm(v3cross(a->ax[ia], b->ax[ib]));
    if (v3dot(n, d) < 0)
        n = v3scale(n, -1);
    m->n = n; /* from b towards a */
    m->ref = kind == 0 ? 1 : kind == 1 ? 2 : 0;
    m->ref_axis = kind == 0 ? ia : ib;
    if (kind == 0) {
        face_contact(a, ia, v3scale(n, -1), b, m);
    } else if (kind == 1) {
        face_contact(b, ib, n, a, m);
    } else {
        m->ref = 3;
        m->ref_axis = 3 * ia + ib;
        edge_contact(a, ia, b, ib, n, best, m);
    }
    if (m->np == 0) {
        m->ref = 0;
        /* Touching along the axis but the clipped face lies just outside (rounding at a
         * grazing edge): one point at the centre of the overlap keeps the push. */
        vec3 pa = v3madd(a->c, n, -radius_along(a, n));
        vec3 pb = v3madd(b->c, n, radius_along(b, n));
        m->p[0] = v3scale(v3add(pa, pb), 0.5);
        m->depth[0] = best;
        m->np = 1;
    }
    reduce(m);
    return m->np;
}

int sim_contact_sphere_box(vec3 c, double r, const sim_obb *b, sim_manifold *m)
{
    m->np = 0;
    vec3 d = v3sub(c, b->c);
    if (v3dot(d, d) > (r + b->r) * (r + b->r))
        return 0;
    double l[3], h[3] = {b->h.x, b->h.y, b->h.z}, q[3];
    for (int k = 0; k < 3; k++) {
        l[k] = v3dot(d, b->ax[k]);
        q[k] = sim_clamp(l[k], -h[k], h[k]);
    }
    vec3 dl = v3(l[0] - q[0], l[1] - q[1], l[2] - q[2]);
    double d2 = v3dot(dl, dl);
    vec3 nl;
    double pen;
    if (d2 > 1e-24) {
        if (d2 >= r * r)
            return 0;
        double dist = sqrt(d2);
        nl = v3scale(dl, 1.0 / dist);
        pen = r - dist;
    } else {
        /* The centre is inside: out through the nearest face. */
        int k = 0;
        double best = INFINITY;
        for (int i = 0; i < 3; i++)
            if (h[i] - fabs(l[i]) < best) {
                best = h[i] - fabs(l[i]);
                k = i;
            }
        nl = v3(0, 0, 0);
        if (k == 0)
            nl.x = l[0] >= 0 ? 1 : -1;
        else if (k == 1)
            nl.y = l[1] >= 0 ? 1 : -1;
        else
            nl.z = l[2] >= 0 ? 1 : -1;
        pen = best + r;
    }
    m->n = v3add(v3add(v3scale(b->ax[0], nl.x), v3scale(b->ax[1], nl.y)), v3scale(b->ax[2], nl.z));
    m->p[0] = v3madd(c, m->n, -(r - 0.5 * pen));
    m->depth[0] = pen;
    m->np = 1;
    return 1;
}

int sim_contact_box_ground(const sim_obb *a, double ground_z, sim_manifold *m)
{
    m->np = 0;
    m->n = v3(0, 0, 1);
    double ez = a->h.x * fabs(a->ax[0].z) + a->h.y * fabs(a->ax[1].z) + a->h.z * fabs(a->ax[2].z);
    if (a->c.z - ez > ground_z)
        return 0;
    for (int i = 0; i < 8; i++) {
        vec3 p = a->c;
        for (int k = 0; k < 3; k++)
            p = v3madd(p, a->ax[k], ((i >> k) & 1 ? 1.0 : -1.0) * half_k(a, k));
        double depth = ground_z - p.z;
        if (depth > 0) {
            m->p[m->np] = p; /* the corner itself, where the friction anchor is */
            m->depth[m->np] = depth;
            m->np++;
        }
    }
    reduce(m);
    return m->np;
}
