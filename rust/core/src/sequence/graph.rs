//! Which mapping frames a sequence path may step or jump between.

use crate::error::{HctError, Result};

/// The mapping run as the sequence filter sees it.
///
/// - A *segment* is a maximal run of consecutive mapping frames of one session; steps
///   stay inside it.
/// - A *pass* is a maximal run of consecutive frames of one segment on one node.
/// - Junctions: a frame may jump to any frame of another pass of its own node (a
///   place seen again: loop closures, a second session), and to any frame of a node
///   joined to its own by a map edge that no two consecutive frames realise (an edge
///   that consecutive frames realise is already a step).
#[derive(Debug, Clone)]
pub struct SequenceGraph {
    pub(crate) node: Vec<u32>,
    /// Per frame, the last frame of its segment.
    pub(crate) seg_hi: Vec<u32>,
    pub(crate) pass: Vec<u32>,
    /// Per pass, its first unit (and one past the last pass's end) and its node.
    pub(crate) pass_start: Vec<u32>,
    pub(crate) pass_node: Vec<u32>,
    pub(crate) n_nodes: usize,
    /// Per node, the nodes joined to it by an edge that no consecutive frames realise (CSR).
    pub(crate) link_start: Vec<u32>,
    pub(crate) links: Vec<u32>,
    /// Some frame can jump (computed once).
    pub(crate) junctions: bool,
}

impl SequenceGraph {
    /// `node[j]` and `session[j]` of each mapping frame `j`, in mapping order, and the
    /// map's edges between nodes `0..n_nodes`.
    pub fn new(node: &[u32], session: &[u32], edges: &[(u32, u32)], n_nodes: usize) -> Result<SequenceGraph> {
        let m = node.len();
        if m == 0 {
            return Err(HctError::InvalidArgument("a sequence graph needs at least one mapping frame".into()));
        }
        if session.len() != m {
            return Err(HctError::LengthMismatch { what: "sessions", expected: m, got: session.len() });
        }
        if m > u32::MAX as usize {
            return Err(HctError::InvalidArgument(format!("{m} mapping frames, more than 2^32 - 1")));
        }
        if let Some(j) = node.iter().position(|&a| a as usize >= n_nodes) {
            return Err(HctError::InvalidArgument(format!("frame {j} is on node {}, outside 0..{n_nodes}", node[j])));
        }
        if let Some(&(a, b)) = edges.iter().find(|&&(a, b)| a as usize >= n_nodes || b as usize >= n_nodes) {
            return Err(HctError::InvalidArgument(format!("edge ({a}, {b}) refers to a node outside 0..{n_nodes}")));
        }
        let mut seg_hi = vec![0u32; m];
        let mut pass = vec![0u32; m];
        for j in 1..m {
            let same = session[j] == session[j - 1] && node[j] == node[j - 1];
            pass[j] = pass[j - 1] + u32::from(!same);
        }
        let mut hi = m - 1;
        for j in (0..m).rev() {
            if j + 1 < m && session[j] != session[j + 1] {
                hi = j;
            }
            seg_hi[j] = hi as u32;
        }
        // Edges realised by consecutive frames of one segment.
        let mut realised = std::collections::HashSet::new();
        for j in 1..m {
            if session[j] == session[j - 1] && node[j] != node[j - 1] {
                realised.insert((node[j - 1].min(node[j]), node[j - 1].max(node[j])));
            }
        }
        let mut adj: Vec<Vec<u32>> = vec![Vec::new(); n_nodes];
        for &(a, b) in edges {
            if a != b && !realised.contains(&(a.min(b), a.max(b))) {
                adj[a as usize].push(b);
                adj[b as usize].push(a);
            }
        }
        let mut link_start = Vec::with_capacity(n_nodes + 1);
        let mut links = Vec::new();
        link_start.push(0);
        for mut v in adj {
            v.sort_unstable();
            v.dedup();
            links.extend(v);
            link_start.push(links.len() as u32);
        }
        let mut pass_start = vec![0u32];
        let mut pass_node = vec![node[0]];
        for j in 1..m {
            if pass[j] != pass[j - 1] {
                pass_start.push(j as u32);
                pass_node.push(node[j]);
            }
        }
        pass_start.push(m as u32);
        let mut g = SequenceGraph {
            node: node.to_vec(),
            seg_hi,
            pass,
            pass_start,
            pass_node,
            n_nodes,
            link_start,
            links,
            junctions: false,
        };
        g.junctions = g.find_junctions();
        Ok(g)
    }

    /// Number of mapping frames.
    pub fn len(&self) -> usize {
        self.node.len()
    }

    /// Never true: a graph has at least one frame.
    pub fn is_empty(&self) -> bool {
        self.node.is_empty()
    }

    /// True when some frame can jump (a node with two passes, or an unrealised edge).
    pub fn has_junctions(&self) -> bool {
        self.junctions
    }

    fn find_junctions(&self) -> bool {
        !self.links.is_empty() || {
            let mut passes = vec![u32::MAX; self.n_nodes];
            let mut two = false;
            for (j, &a) in self.node.iter().enumerate() {
                let p = &mut passes[a as usize];
                if *p != u32::MAX && *p != self.pass[j] {
                    two = true;
                    break;
                }
                *p = self.pass[j];
            }
            two
        }
    }
}
