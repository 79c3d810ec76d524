# ] missing before }
avatar: {stiffness: [1, 2}
