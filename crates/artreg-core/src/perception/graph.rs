//! Graph work of region growing: connected components, and labels spread along edges.

use crate::error::{Error, Result};

/// Connected component of each of `n` nodes over undirected `edges`, numbered by their
/// lowest node: node 0's component is 0, the component of the lowest node not in it 1, and so
/// on (the numbering of `scipy.sparse.csgraph.connected_components`). Union-find with path
/// halving and union by size: near-linear in the edges.
///
/// # Errors
/// [`Error::Invalid`] if an edge names a node `>= n`.
pub fn components(n: usize, edges: &[[u32; 2]]) -> Result<Vec<u32>> {
    if n > u32::MAX as usize {
        return Err(Error::Invalid {
            arg: "n",
            message: format!("at most {} nodes, got {n}", u32::MAX),
        });
    }
    if let Some(e) = edges
        .iter()
        .find(|e| e[0] as usize >= n || e[1] as usize >= n)
    {
        return Err(Error::Invalid {
            arg: "edges",
            message: format!("edge {e:?} names a node >= n = {n}"),
        });
    }
    let mut parent: Vec<u32> = (0..n as u32).collect();
    let mut size = vec![1u32; n];
    let find = |parent: &mut Vec<u32>, mut x: u32| -> u32 {
        while parent[x as usize] != x {
            let up = parent[parent[x as usize] as usize];
            parent[x as usize] = up;
            x = up;
        }
        x
    };
    for e in edges {
        let (a, b) = (find(&mut parent, e[0]), find(&mut parent, e[1]));
        if a != b {
            let (big, small) = if size[a as usize] >= size[b as usize] {
                (a, b)
            } else {
                (b, a)
            };
            parent[small as usize] = big;
            size[big as usize] += size[small as usize];
        }
    }
    // Number the roots in order of their lowest node.
    let mut number = vec![u32::MAX; n];
    let mut next = 0;
    let mut out = Vec::with_capacity(n);
    for x in 0..n as u32 {
        let root = find(&mut parent, x) as usize;
        if number[root] == u32::MAX {
            number[root] = next;
            next += 1;
        }
        out.push(number[root]);
    }
    Ok(out)
}
/// Spreads labels (`-1`: none) into unlabelled nodes along `edges`, one hop per step, for at
/// most `steps` steps (`artreg.perception.regions.propagate`).
///
/// Each step reads the labels as they were before it: for every edge in order, an unlabelled
/// end takes the other end's label, first for the second end of each edge, then for the
/// first; a later write wins. So where two fronts meet, the node goes to the one that
/// reaches it first, and a tie within a step to the last edge.
///
/// # Errors
/// [`Error::Invalid`] if an edge names a node out of range.
pub fn spread_labels(labels: &mut [i64], edges: &[[u32; 2]], steps: usize) -> Result<()> {
    let n = labels.len();
    if let Some(e) = edges
        .iter()
        .find(|e| e[0] as usize >= n || e[1] as usize >= n)
    {
        return Err(Error::Invalid {
            arg: "edges",
            message: format!("edge {e:?} names a node >= {n}"),
        });
    }
    // A labelled node keeps its label, so an edge between two labelled nodes writes nothing
    // ever again: each step runs over the edges (in order) with an unlabelled end only.
    let unlabelled_end = |l: &[i64], e: &[u32; 2]| l[e[0] as usize] < 0 || l[e[1] as usize] < 0;
    let mut active: Vec<[u32; 2]> = edges
        .iter()
        .filter(|e| unlabelled_end(labels, e))
        .copied()
        .collect();
    let mut before = labels.to_vec();
    for _ in 0..steps {
        let mut changed = false;
        for &[a, b] in &active {
            let (la, lb) = (before[a as usize], before[b as usize]);
            if la >= 0 && lb < 0 {
                labels[b as usize] = la;
                changed = true;
            }
        }
        for &[a, b] in &active {
            let (la, lb) = (before[a as usize], before[b as usize]);
            if lb >= 0 && la < 0 {
                labels[a as usize] = lb;
                changed = true;
            }
        }
        if !changed {
            break;
        }
        active.retain(|e| unlabelled_end(labels, e));
        for &[a, b] in &active {
            before[a as usize] = labels[a as usize];
            before[b as usize] = labels[b as usize];
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn components_are_numbered_by_their_lowest_node() {
        // 0-3-5, 1-4, 2 alone, 6-7 (edges in any order and direction, a repeated edge).
        let edges = [[5, 3], [3, 0], [4, 1], [7, 6], [6, 7], [0, 3]];
        assert_eq!(components(8, &edges).unwrap(), vec![0, 1, 2, 0, 1, 0, 3, 3]);
        assert_eq!(components(3, &[]).unwrap(), vec![0, 1, 2]);
        assert!(components(3, &[[0, 3]]).is_err());
    }

    #[test]
    fn labels_spread_one_hop_a_step_and_the_first_front_wins() {
        // A chain 0-1-2-3-4-5 labelled 7 at node 0 and 9 at node 5; a node 6 hanging off 4.
        let edges = [[0, 1], [1, 2], [2, 3], [3, 4], [4, 5], [4, 6]];
        let start = [7, -1, -1, -1, -1, 9, -1];
        let mut one = start;
        spread_labels(&mut one, &edges, 1).unwrap();
        assert_eq!(one, [7, 7, -1, -1, 9, 9, -1]);
        let mut all = start;
        spread_labels(&mut all, &edges, 10).unwrap();
        // Node 2 from the left at step 2, node 3 from the right at step 2, node 6 via 4.
        assert_eq!(all, [7, 7, 7, 9, 9, 9, 9]);
        // Both fronts reach node 2 in the same step: the later edge (2-3, right) wins.
        let mut tie = [7, -1, -1, -1, 9];
        spread_labels(&mut tie, &edges[..4], 10).unwrap();
        assert_eq!(tie, [7, 7, 9, 9, 9]);
        let mut none = start;
        spread_labels(&mut none, &edges, 0).unwrap();
        assert_eq!(none, start);
        assert!(spread_labels(&mut [0, -1], &[[0, 2]], 1).is_err());
    }
}
