use rustc_hash::FxHashMap;

/// Neighbour-list-aligned history storage with ID-keyed transfer at re-neighbouring.
#[derive(Debug, Default, Clone)]
pub struct ContactHistory {
    /// Values per contact (0 means no storage at all).
    len: usize,
    /// Start slot of each `ii` entry of the list, length inum + 1.
    offsets: Vec<usize>,
    /// Atom IDs (tag_i, tag_j) of each slot at the last rebuild.
    keys: Vec<(i32, i32)>,
    /// History values, `len` per slot.
    values: Vec<f64>,
    /// Neighbour-list build counter that the slots correspond to.
    build: Option<i64>,
    /// The values that keep their sign when a pair's history passes from (i, j) to (j, i)
    /// (empty: all are negated).
    kept_sign: Vec<bool>,
}

/// The shape of a neighbour list, as far as the history needs it.
pub struct ListShape<'a> {
    /// Owner of each `ii` entry.
    pub ilist: &'a [i32],
    /// Number of neighbours of each atom (indexed by local atom index).
    pub numneigh: &'a [i32],
    /// First neighbour pointer of each atom (indexed by local atom index).
    pub firstneigh: &'a [*const i32],
}

const NEIGHMASK: i32 = 0x1FFF_FFFF;

impl ContactHistory {
    pub fn new(len: usize) -> Self {
        ContactHistory { len, ..Default::default() }
    }

    /// Storage of `len` values per contact of which those marked in `kept_sign` (length `len`)
    /// keep their sign at a transfer from (i, j) to (j, i), the others being negated (LAMMPS's
    /// `transfer_history_factor`).
    pub fn with_kept_signs(len: usize, kept_sign: Vec<bool>) -> Self {
        assert_eq!(kept_sign.len(), len, "one sign flag per history value");
        let kept_sign = if kept_sign.iter().any(|&k| k) { kept_sign } else { Vec::new() };
        ContactHistory { len, kept_sign, ..Default::default() }
    }

    /// The sign flags of [`ContactHistory::with_kept_signs`] (empty: all negated).
    pub fn kept_signs(&self) -> &[bool] {
        &self.kept_sign
    }

    /// Values per contact.
    pub fn len_per_contact(&self) -> usize {
        self.len
    }

    /// The list build the slots were last matched to (None before the first sync).
    pub fn synced_build(&self) -> Option<i64> {
        self.build
    }

    /// Number of contacts that currently hold non-zero history.
    pub fn active_contacts(&self) -> usize {
        if self.len == 0 {
            return 0;
        }
        self.values.chunks_exact(self.len).filter(|h| h.iter().any(|&v| v != 0.0)).count()
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.offsets.capacity() * 8 + self.keys.capacity() * 8 + self.values.capacity() * 8
    }

    /// Makes the slots match the list: a no-op when the list has not been rebuilt since the
    /// last call (`build` unchanged and same shape); otherwise transfers history by atom IDs.
    ///
    /// # Safety
    /// `firstneigh[i]` must point to `numneigh[i]` valid entries for each `i` in `ilist`, and
    /// `tag` must cover every index in the list.
    pub unsafe fn sync(&mut self, build: i64, list: &ListShape, tag: &[i32]) {
        if self.len == 0 {
            return;
        }
        if self.matches(build, list) {
            return;
        }
        let inum = list.ilist.len();
        let total: usize = list.ilist.iter().map(|&i| list.numneigh[i as usize] as usize).sum();
        // Old contacts with non-zero history, keyed by their ordered atom IDs.
        let mut old: FxHashMap<(i32, i32), usize> = FxHashMap::default();
        for (s, key) in self.keys.iter().enumerate() {
            let h = &self.values[s * self.len..(s + 1) * self.len];
            if h.iter().any(|&v| v != 0.0) {
                old.insert(*key, s);
            }
        }
        let mut offsets = Vec::with_capacity(inum + 1);
        let mut keys = Vec::with_capacity(total);
        let mut values = vec![0.0; total * self.len];
        let mut slot = 0;
        for &i in list.ilist {
            let i = i as usize;
            offsets.push(slot);
            let n = list.numneigh[i] as usize;
            let jlist = std::slice::from_raw_parts(list.firstneigh[i], n);
            for &jraw in jlist {
                let j = (jraw & NEIGHMASK) as usize;
                let key = (tag[i], tag[j]);
                if !old.is_empty() {
                    let dst = &mut values[slot * self.len..(slot + 1) * self.len];
                    if let Some(&s) = old.get(&key) {
                        dst.copy_from_slice(&self.values[s * self.len..(s + 1) * self.len]);
                    } else if let Some(&s) = old.get(&(key.1, key.0)) {
                        self.transferred(&self.values[s * self.len..(s + 1) * self.len], dst);
                    }
                }
                keys.push(key);
                slot += 1;
            }
        }
        offsets.push(slot);
        self.offsets = offsets;
        self.keys = keys;
        self.values = values;
        self.build = Some(build);
    }

    /// History of the contacts of list entry `ii` (`numneigh * len` values), or an empty slice
    /// when no history is stored.
    #[inline(always)]
    pub fn row_mut(&mut self, ii: usize) -> &mut [f64] {
        if self.len == 0 {
            return &mut [];
        }
        let (a, b) = (self.offsets[ii], self.offsets[ii + 1]);
        &mut self.values[a * self.len..b * self.len]
    }

    /// The start slot of every list entry (inum + 1 of them; empty when no history is stored)
    /// and all values, `len_per_contact` per slot: entry `ii`'s neighbour `jj` holds
    /// `values[(offsets[ii] + jj) * len..][..len]`.
    #[inline(always)]
    pub fn slots_mut(&mut self) -> (&[usize], &mut [f64]) {
        (&self.offsets, &mut self.values)
    }

    /// Read-only view of [`ContactHistory::row_mut`].
    pub fn row(&self, ii: usize) -> &[f64] {
        if self.len == 0 {
            return &[];
        }
        let (a, b) = (self.offsets[ii], self.offsets[ii + 1]);
        &self.values[a * self.len..b * self.len]
    }

    /// The values a contact's history takes when it passes from (i, j) to (j, i): those marked in
    /// the sign flags keep their sign, the others are negated (`values` and `out` of length
    /// `len_per_contact`).
    pub fn transferred(&self, values: &[f64], out: &mut [f64]) {
        for (k, (o, v)) in out.iter_mut().zip(values).enumerate() {
            *o = if self.kept_sign.get(k) == Some(&true) { *v } else { -*v };
        }
    }

    /// Whether the slots match this list: the list build they were last synced to, and its shape.
    pub fn matches(&self, build: i64, list: &ListShape) -> bool {
        let inum = list.ilist.len();
        if self.build != Some(build) || self.offsets.len() != inum + 1 {
            return false;
        }
        let total: usize = list.ilist.iter().map(|&i| list.numneigh[i as usize] as usize).sum();
        self.offsets[inum] == total
    }

    /// The contacts that hold non-zero history, in list order, for per-atom storage between
    /// list builds: calls `f(i, j, values)` with the atom indices of the list entry (i owned,
    /// j owned or ghost) and its `len_per_contact` values. Returns the number of contacts.
    /// The slots must match the list ([`ContactHistory::matches`]); nothing is reported
    /// when no history is stored or the slots were never synced.
    ///
    /// # Safety
    /// As [`ContactHistory::sync`].
    pub unsafe fn for_each_stored(&self, list: &ListShape, mut f: impl FnMut(usize, usize, &[f64])) -> usize {
        if self.len == 0 || self.offsets.is_empty() {
            return 0;
        }
        let mut count = 0;
        for (ii, &i) in list.ilist.iter().enumerate() {
            let i = i as usize;
            let n = list.numneigh[i] as usize;
            let jlist = std::slice::from_raw_parts(list.firstneigh[i], n);
            let base = self.offsets[ii];
            for (jj, &jraw) in jlist.iter().enumerate() {
                let h = &self.values[(base + jj) * self.len..(base + jj + 1) * self.len];
                if h.iter().any(|&v| v != 0.0) {
                    f(i, (jraw & NEIGHMASK) as usize, h);
                    count += 1;
                }
            }
        }
        count
    }

    /// Fills the slots of a freshly built list from per-atom records, as LAMMPS `fix
    /// neigh/history` does after a build: entry (i, j) takes the values of the record of i whose
    /// partner key equals `key[j]`, or zeros. `records(i)` gives atom i's records, each `1 +
    /// len_per_contact` values: the partner's key (its atom ID when the records were written),
    /// then the history relative to i. `key` holds, per atom (owned and ghost), the ID the
    /// records know it by, so that history survives renumbered atom IDs; `tag` the current
    /// IDs, kept for [`ContactHistory::sync`]. A pair whose record is found keeps it only if
    /// `keep(i, j)` (LAMMPS keeps it for pairs that touch at the build, or for all pairs when a
    /// model is in contact beyond touching). Afterwards the slots match `build`.
    ///
    /// # Safety
    /// As [`ContactHistory::sync`]; `key` and `tag` must cover every index in the list.
    pub unsafe fn import<'r>(
        &mut self,
        build: i64,
        list: &ListShape,
        tag: &[i32],
        key: &[i32],
        records: impl Fn(usize) -> &'r [f64],
        keep: impl Fn(usize, usize) -> bool,
    ) {
        if self.len == 0 {
            return;
        }
        let stride = 1 + self.len;
        let inum = list.ilist.len();
        let total: usize = list.ilist.iter().map(|&i| list.numneigh[i as usize] as usize).sum();
        self.offsets.clear();
        self.offsets.reserve(inum + 1);
        self.keys.clear();
        self.keys.reserve(total);
        self.values.clear();
        self.values.resize(total * self.len, 0.0);
        let mut slot = 0;
        for &i in list.ilist {
            let i = i as usize;
            self.offsets.push(slot);
            let n = list.numneigh[i] as usize;
            let jlist = std::slice::from_raw_parts(list.firstneigh[i], n);
            let rec = records(i);
            for &jraw in jlist {
                let j = (jraw & NEIGHMASK) as usize;
                if !rec.is_empty() {
                    let want = key[j] as f64;
                    if let Some(r) = rec.chunks_exact(stride).find(|r| r[0] == want) {
                        if keep(i, j) {
                            self.values[slot * self.len..(slot + 1) * self.len].copy_from_slice(&r[1..]);
                        }
                    }
                }
                self.keys.push((tag[i], tag[j]));
                slot += 1;
            }
        }
        self.offsets.push(slot);
        self.build = Some(build);
    }

    /// Forgets everything (e.g. after the model table changed).
    pub fn clear(&mut self) {
        self.offsets.clear();
        self.keys.clear();
        self.values.clear();
        self.build = None;
    }
}
