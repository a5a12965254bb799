//! Contour trees (SPEC §2): the containment forest of one slice's contours under the
//! virtual hollow contour (VHC), given as a parent list.

use crate::error::{CoreError, Result, Side};

/// The contour tree of one slice.
///
/// Contour `j`'s parent is `parent[j]` (`None` is the VHC). Construction validates that
/// every contour reaches the VHC (no index out of range, no cycle).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ContourTree {
    parent: Vec<Option<usize>>,
    children: Vec<Vec<usize>>,
    roots: Vec<usize>,
    depth: Vec<usize>,
    /// Contours sorted by (depth, index): every parent comes before its children.
    order: Vec<usize>,
    /// Number of contours in the subtree of each contour (itself included).
    subtree_size: Vec<usize>,
}

impl ContourTree {
    /// `n` contours side by side (a flat slice).
    pub fn flat(n: usize) -> Self {
        Self::build(vec![None; n])
    }

    /// From a parent list where `-1` is the VHC.
    pub fn from_parents(parents: &[i64]) -> Result<Self> {
        Self::from_parents_on(parents, None)
    }

    /// As [`ContourTree::from_parents`], naming the side in error messages.
    pub fn from_parents_on(parents: &[i64], side: Option<Side>) -> Result<Self> {
        let n = parents.len();
        let mut parent = Vec::with_capacity(n);
        for (j, &p) in parents.iter().enumerate() {
            if p == -1 {
                parent.push(None);
            } else if p < -1 || p as u64 >= n as u64 {
                let range = if n == 0 {
                    String::from("there are no contours")
                } else {
                    format!("valid parents are -1 (the VHC) and 0..{}", n - 1)
                };
                return Err(CoreError::tree(
                    side,
                    format!("contour {j} has parent {p}, which is out of range ({range})"),
                ));
            } else if p as usize == j {
                return Err(CoreError::tree(
                    side,
                    format!("contour {j} is its own parent (a cycle)"),
                ));
            } else {
                parent.push(Some(p as usize));
            }
        }
        // Cycle detection: colour 0 = unseen, 1 = on the current path, 2 = reaches the VHC.
        let mut colour = vec![0u8; n];
        let mut path = Vec::new();
        for start in 0..n {
            let mut j = start;
            path.clear();
            loop {
                match colour[j] {
                    2 => break,
                    1 => {
                        let pos = path.iter().position(|&x| x == j).unwrap_or(0);
                        let cyc: Vec<String> =
                            path[pos..].iter().map(|x: &usize| x.to_string()).collect();
                        return Err(CoreError::tree(
                            side,
                            format!(
                                "contours {} -> {} form a cycle; every contour must lead to the VHC (-1)",
                                cyc.join(" -> "),
                                j
                            ),
                        ));
                    }
                    _ => {}
                }
                colour[j] = 1;
                path.push(j);
                match parent[j] {
                    None => break,
                    Some(p) => j = p,
                }
            }
            for &x in &path {
                colour[x] = 2;
            }
        }
        Ok(Self::build(parent))
    }

    fn build(parent: Vec<Option<usize>>) -> Self {
        let n = parent.len();
        let mut children = vec![Vec::new(); n];
        let mut roots = Vec::new();
        for (j, p) in parent.iter().enumerate() {
            match p {
                None => roots.push(j),
                Some(p) => children[*p].push(j),
            }
        }
        // Breadth-first from the VHC: parents before children, siblings by index.
        let mut order = Vec::with_capacity(n);
        let mut depth = vec![0usize; n];
        order.extend(roots.iter().copied());
        for &r in &roots {
            depth[r] = 1;
        }
        let mut head = 0;
        while head < order.len() {
            let j = order[head];
            head += 1;
            for &c in &children[j] {
                depth[c] = depth[j] + 1;
                order.push(c);
            }
        }
        let mut subtree_size = vec![1usize; n];
        for &j in order.iter().rev() {
            if let Some(p) = parent[j] {
                subtree_size[p] += subtree_size[j];
            }
        }
        ContourTree { parent, children, roots, depth, order, subtree_size }
    }

    pub fn len(&self) -> usize {
        self.parent.len()
    }
    pub fn is_empty(&self) -> bool {
        self.parent.is_empty()
    }
    pub fn parent(&self, j: usize) -> Option<usize> {
        self.parent[j]
    }
    pub fn parents(&self) -> &[Option<usize>] {
        &self.parent
    }
    /// The parent list with `-1` for the VHC.
    pub fn parent_list(&self) -> Vec<i64> {
        self.parent.iter().map(|p| p.map_or(-1, |p| p as i64)).collect()
    }
    pub fn children(&self, j: usize) -> &[usize] {
        &self.children[j]
    }
    /// Contours whose parent is the VHC.
    pub fn roots(&self) -> &[usize] {
        &self.roots
    }
    /// Depth of a contour: 1 for the children of the VHC.
    pub fn depth(&self, j: usize) -> usize {
        self.depth[j]
    }
    /// Largest depth (0 for an empty slice).
    pub fn max_depth(&self) -> usize {
        self.depth.iter().copied().max().unwrap_or(0)
    }
    pub fn is_flat(&self) -> bool {
        self.parent.iter().all(|p| p.is_none())
    }
    /// Contours in breadth-first order (parents before children).
    pub fn order(&self) -> &[usize] {
        &self.order
    }
    pub fn subtree_size(&self, j: usize) -> usize {
        self.subtree_size[j]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builds_and_orders() {
        let t = ContourTree::from_parents(&[-1, -1, -1, 2]).unwrap();
        assert_eq!(t.roots(), &[0, 1, 2]);
        assert_eq!(t.children(2), &[3]);
        assert_eq!(t.depth(3), 2);
        assert_eq!(t.order(), &[0, 1, 2, 3]);
        assert_eq!(t.subtree_size(2), 2);
        assert!(!t.is_flat());
        assert_eq!(t.max_depth(), 2);
    }

    #[test]
    fn rejects_out_of_range_and_cycles() {
        let e = ContourTree::from_parents(&[-1, 5]).unwrap_err();
        assert!(e.to_string().contains("contour 1 has parent 5"), "{e}");
        let e = ContourTree::from_parents(&[-2]).unwrap_err();
        assert!(e.to_string().contains("out of range"), "{e}");
        let e = ContourTree::from_parents(&[1, 0]).unwrap_err();
        assert!(e.to_string().contains("cycle"), "{e}");
        let e = ContourTree::from_parents(&[-1, 2, 3, 1]).unwrap_err();
        assert!(e.to_string().contains("1 -> 2 -> 3 -> 1"), "{e}");
        let e = ContourTree::from_parents(&[0]).unwrap_err();
        assert!(e.to_string().contains("own parent"), "{e}");
        let e = ContourTree::from_parents_on(&[3], Some(Side::Upper)).unwrap_err();
        assert!(e.to_string().starts_with("upper slice: "), "{e}");
    }
}
