//! A texture: levels (singular, mip or rip), each holding one image per
//! (layer, face), in KTX2 order (layer-major, then face +X -X +Y -Y +Z -Z).

use super::Image;

/// The level structure of a texture, as data (after exrs' `Levels`).
#[derive(Debug, Clone, PartialEq)]
pub enum Levels<T> {
    /// One resolution only.
    Singular(T),
    /// Level l is max(1, floor(n / 2^l)) in both directions.
    Mip(Vec<T>),
    /// Level (i, j) is max(1, w >> i) x max(1, h >> j); stored row-major in j,
    /// i.e. `levels[j * x_count + i]`.
    Rip { x_count: usize, y_count: usize, levels: Vec<T> },
}

impl<T> Levels<T> {
    /// All levels, in storage order (largest first).
    pub fn as_slice(&self) -> &[T] {
        match self {
            Levels::Singular(t) => std::slice::from_ref(t),
            Levels::Mip(v) => v,
            Levels::Rip { levels, .. } => levels,
        }
    }
    pub fn as_mut_slice(&mut self) -> &mut [T] {
        match self {
            Levels::Singular(t) => std::slice::from_mut(t),
            Levels::Mip(v) => v,
            Levels::Rip { levels, .. } => levels,
        }
    }
    pub fn len(&self) -> usize {
        self.as_slice().len()
    }
    pub fn is_empty(&self) -> bool {
        self.as_slice().is_empty()
    }
    /// The largest level.
    pub fn base(&self) -> &T {
        &self.as_slice()[0]
    }
    /// Apply f to every level, keeping the structure.
    pub fn map<U>(self, mut f: impl FnMut(T) -> U) -> Levels<U> {
        match self {
            Levels::Singular(t) => Levels::Singular(f(t)),
            Levels::Mip(v) => Levels::Mip(v.into_iter().map(f).collect()),
            Levels::Rip { x_count, y_count, levels } => {
                Levels::Rip { x_count, y_count, levels: levels.into_iter().map(f).collect() }
            }
        }
    }
    /// Like [`map`](Self::map), stopping at the first error.
    ///
    /// # Errors
    /// The first error `f` returns.
    pub fn try_map<U, E>(self, mut f: impl FnMut(T) -> Result<U, E>) -> Result<Levels<U>, E> {
        Ok(match self {
            Levels::Singular(t) => Levels::Singular(f(t)?),
            Levels::Mip(v) => Levels::Mip(v.into_iter().map(f).collect::<Result<_, _>>()?),
            Levels::Rip { x_count, y_count, levels } => {
                Levels::Rip { x_count, y_count, levels: levels.into_iter().map(f).collect::<Result<_, _>>()? }
            }
        })
    }
}

/// Levels of surfaces; every level holds `layers * faces` images.
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    /// 1, or 6 for a cube map.
    pub faces: u32,
    /// Array layers (1 for a non-array texture).
    pub layers: u32,
    /// True when the file declares an array (KTX2 layerCount > 0), even of one layer.
    pub is_array: bool,
    /// Each level: `layers * faces` images, index `layer * faces + face`.
    pub levels: Levels<Vec<Image>>,
}

impl Texture {
    /// A plain 2D texture of one image.
    #[must_use]
    pub fn single(image: Image) -> Self {
        Texture { faces: 1, layers: 1, is_array: false, levels: Levels::Singular(vec![image]) }
    }

    /// A 2D mip chain (largest first).
    #[must_use]
    pub fn mip(levels: Vec<Image>) -> Self {
        Texture {
            faces: 1,
            layers: 1,
            is_array: false,
            levels: Levels::Mip(levels.into_iter().map(|i| vec![i]).collect()),
        }
    }

    /// The first image of the largest level.
    #[must_use]
    pub fn base(&self) -> &Image {
        &self.levels.base()[0]
    }

    /// The first image of the largest level, moved out (the rest dropped).
    #[must_use]
    pub fn into_base(self) -> Image {
        match self.levels {
            Levels::Singular(mut images) => images.swap_remove(0),
            Levels::Mip(mut levels) | Levels::Rip { mut levels, .. } => levels.swap_remove(0).swap_remove(0),
        }
    }

    /// Every image, level by level.
    pub fn images(&self) -> impl Iterator<Item = &Image> {
        self.levels.as_slice().iter().flatten()
    }

    pub fn images_mut(&mut self) -> impl Iterator<Item = &mut Image> {
        self.levels.as_mut_slice().iter_mut().flatten()
    }

    #[must_use]
    pub fn is_cube(&self) -> bool {
        self.faces == 6
    }
}

/// Size of mip level `l` of an `n`-texel side: max(1, floor(n / 2^l)).
#[must_use]
pub fn level_size(n: u32, l: u32) -> u32 {
    n.checked_shr(l).unwrap_or(0).max(1)
}

/// Number of levels of a full mip chain: floor(log2(max(w, h))) + 1.
#[must_use]
pub fn full_chain_len(w: u32, h: u32) -> u32 {
    32 - w.max(h).max(1).leading_zeros()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_sizes_follow_gl_rules() {
        assert_eq!(full_chain_len(1, 1), 1);
        assert_eq!(full_chain_len(257, 129), 9);
        assert_eq!(full_chain_len(16385, 3), 15);
        assert_eq!((0..9).map(|l| level_size(257, l)).collect::<Vec<_>>(), [257, 128, 64, 32, 16, 8, 4, 2, 1]);
        assert_eq!(level_size(3, 5), 1);
        assert_eq!(level_size(3, 40), 1);
    }
}
