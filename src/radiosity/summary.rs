//! One line on a solve, and a stochastic solution's noise: what
//! `bounce radiosity` and the window's `--radiosity` print when it ends.

use super::Solved;

impl Solved {
    /// One line: mesh passes, steps, what is left, the power books.
    pub fn summary(&self, seconds: f64) -> String {
        let s = self;
        let p: Vec<String> = s.passes.iter().map(|n| n.to_string()).collect();
        let sol = &s.solution;
        // What `left` is: unshot power (shooting), walks whose hit found no
        // element (stochastic), or what the books do not balance by before
        // the last sweep (hierarchical).
        let left = if sol.links > 0 {
            "unconverged"
        } else if !sol.std_error.is_empty() {
            "lost"
        } else {
            "unshot"
        };
        let books = if sol.injected > 0.0 {
            format!(
                ", absorbed {:.4} + escaped {:.4} + {left} {:.4} of the injected power",
                sol.absorbed / sol.injected,
                sol.escaped / sol.injected,
                sol.left / sol.injected
            )
        } else {
            String::new()
        };
        let noise = match s.noise() {
            Some((mean, worst)) => format!(
                "; standard error of B {:.2} % (area-weighted RMS over the lit elements), largest {:.1} %",
                100.0 * mean,
                100.0 * worst
            ),
            None => String::new(),
        };
        let links = if sol.cluster_links > 0 {
            format!(
                ", {} links ({} between clusters)",
                sol.links, sol.cluster_links
            )
        } else if sol.links > 0 {
            format!(", {} links", sol.links)
        } else {
            String::new()
        };
        let cuts = match &s.cuts {
            Some(c) => format!(
                ", cut along {} boundaries of direct light ({} seams) into {} pieces (the cuts' share {:.1})",
                c.boundaries, c.seams, c.pieces, c.share
            ),
            None => String::new(),
        };
        format!(
            "radiosity: {} elements ({} pass(es): {}){cuts}{links}, {} {} in {seconds:.2} s{books}{noise}",
            s.mesh.elements.len(),
            s.passes.len(),
            p.join(" → "),
            sol.steps,
            if sol.std_error.is_empty() {
                "steps"
            } else {
                "particles"
            }
        )
    }

    /// A stochastic solution's relative standard error of B: the area-weighted
    /// RMS over the elements with light, relative to their mean B, and the
    /// largest relative error of an element with at least 1 % of the mean
    /// (σ and B summed over the channels).
    pub fn noise(&self) -> Option<(f64, f64)> {
        let s = self;
        let sol = &s.solution;
        if sol.std_error.is_empty() {
            return None;
        }
        let sum = |v: glam::Vec3| (v.x + v.y + v.z) as f64;
        let (mut var, mut level, mut area) = (0.0, 0.0, 0.0);
        for (j, e) in s.mesh.elements.iter().enumerate() {
            let b = sum(sol.radiosity[j]);
            if b > 0.0 {
                let a = e.area as f64;
                var += sum(sol.std_error[j]).powi(2) * a;
                level += b * a;
                area += a;
            }
        }
        if level <= 0.0 {
            return Some((0.0, 0.0));
        }
        let mean_b = level / area;
        let worst = s
            .mesh
            .elements
            .iter()
            .enumerate()
            .filter(|(j, _)| sum(sol.radiosity[*j]) > 0.01 * mean_b)
            .map(|(j, _)| sum(sol.std_error[j]).abs() / sum(sol.radiosity[j]))
            .fold(0.0, f64::max);
        Some(((var / area).sqrt() / mean_b, worst))
    }
}
